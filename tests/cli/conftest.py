"""Fixtures shared by the CLI tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from splice_neural.model.checkpoint import save_checkpoint
from splice_neural.train.config import TrainConfig
from tests.tiny_models import tiny_model


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    """A tiny random network saved as a checkpoint folder (one per test module)."""
    model = tiny_model(seed=4)
    directory = tmp_path_factory.mktemp("ckpt")
    save_checkpoint(model, TrainConfig(model=model.config), directory)
    return directory
