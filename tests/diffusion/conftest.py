"""Fixtures of the diffusion tests: a tiny random model and toy chairs."""

from __future__ import annotations

import pytest

from splice_neural.diffusion import DiffusionModel
from splice_neural.diffusion.synthetic_part_sets import random_box_chairs
from tests.diffusion.diffusion_helpers import LATENT, random_tiny_model


@pytest.fixture(scope="module")
def model() -> DiffusionModel:
    return random_tiny_model()


@pytest.fixture(scope="module")
def chairs():
    return random_box_chairs(8, latent_dim=LATENT, seed=1)


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    """Every test here runs tiny networks on one thread (see the root conftest)."""
