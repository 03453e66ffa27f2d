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


@pytest.fixture
def one_torch_thread():
    """Tiny tensors: one thread avoids OpenMP oversubscription on a shared 2-core box."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
