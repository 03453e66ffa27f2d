import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "splice",
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "splice"))


@pytest.fixture
def registry():
    """Built-in plugins only. Immutable, so sharing it across hypothesis examples is safe."""
    from splice_core.plugins import PluginRegistry

    return PluginRegistry(autoload=False)
