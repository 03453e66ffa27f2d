import pytest
import torch

from splice_neural.model.config import ModelConfig
from tests.tiny_models import TINY_MODEL

TINY = TINY_MODEL


@pytest.fixture
def tiny_config() -> ModelConfig:
    return ModelConfig(**TINY)


@pytest.fixture
def tiny_inputs():
    """B=2 shapes, P=4 slots (the second shape has 3 valid parts), N=50 points."""
    gen = torch.Generator().manual_seed(0)
    voxels = torch.rand(2, 4, 8, 8, 8, generator=gen) > 0.6
    centroids = torch.rand(2, 4, 3, generator=gen) - 0.5
    valid = torch.tensor([[True, True, True, True], [True, True, True, False]])
    points = torch.rand(2, 50, 3, generator=gen) - 0.5
    return voxels, centroids, valid, points


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    """Every test here runs tiny networks on one thread (see the root conftest)."""
