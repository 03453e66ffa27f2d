"""Tiny diffusion models shared by the diffusion tests."""

from __future__ import annotations

import torch

from splice_neural.diffusion import DiffusionConfig, DiffusionModel

LATENT = 8


def tiny_config(**overrides) -> DiffusionConfig:
    settings = dict(latent_dim=LATENT, max_parts=12, width=32, layers=2, heads=4, time_frequencies=8, z_std=1.0)
    settings.update(overrides)
    return DiffusionConfig(**settings)


def random_tiny_model(seed: int = 0, **overrides) -> DiffusionModel:
    """A tiny model whose zero-initialised layers are randomised, so it is not the identity."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = DiffusionModel(tiny_config(**overrides))
        with torch.no_grad():
            for parameter in model.parameters():
                if not parameter.any():
                    parameter.normal_(0.0, 0.05)
    return model.eval()
