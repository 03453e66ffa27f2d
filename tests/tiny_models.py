"""The tiny random SPLICE network that unit tests use instead of the shipped checkpoint."""

from __future__ import annotations

import torch

from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel

#: ModelConfig fields of a network small enough to train a step in milliseconds.
TINY_MODEL = dict(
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


def tiny_model_config(**overrides) -> ModelConfig:
    return ModelConfig(**{**TINY_MODEL, **overrides})


def tiny_model(seed: int = 0, **overrides) -> SpliceModel:
    """A seeded random network in eval mode."""
    torch.manual_seed(seed)
    return SpliceModel(tiny_model_config(**overrides)).eval()
