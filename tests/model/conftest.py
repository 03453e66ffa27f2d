import pytest
import torch

from splice_core.model.config import ModelConfig

TINY = dict(
    voxel_resolution=8,
    encoder_base_channels=4,
    encoder_max_channels=16,
    encoder_feature_dim=16,
    latent_dim=8,
    pose_feature_dim=16,
    mixer_hidden_dim=16,
    embed_dim=16,
    width=16,
    heads=4,
    cross_attention_layers=2,
    point_frequencies=4,
    pose_frequencies=3,
)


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
def _one_thread():
    """Tiny tensors: one thread avoids OpenMP oversubscription on a shared 2-core box."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
