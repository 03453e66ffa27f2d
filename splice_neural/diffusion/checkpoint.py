"""Diffusion checkpoints: ``weights.safetensors`` + ``config.json``, never pickles.

``config.json`` is ``{"format": "splice-diffusion", "version": 1, "config": {...},
"metadata": {...}}``. Both files are written atomically, the weights first, so a reader
never sees a config without its weights.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from splice_neural.bundled import DEFAULT_DIFFUSION_DIR
from splice_neural.checkpoint_files import (
    load_weights,
    read_checkpoint_document,
    write_checkpoint,
)
from splice_neural.diffusion.config import DiffusionConfig
from splice_neural.diffusion.model import DiffusionModel

FORMAT_NAME = "splice-diffusion"
FORMAT_VERSION = 1
#: Budget for the shipped weights file.
MAX_WEIGHTS_BYTES = 25 * 1024 * 1024


def save_diffusion(
    model: DiffusionModel,
    directory: str | os.PathLike[str],
    metadata: dict[str, Any] | None = None,
    state: dict[str, torch.Tensor] | None = None,
) -> Path:
    """Write the weights (``state`` or the model's own float32 state dict) and config.

    Args:
        model: the model (gives the config; and the weights unless ``state`` is given).
        directory: target directory (created if needed).
        metadata: extra JSON-able facts (training step, loss, ...).
        state: weights to store instead of ``model.state_dict()`` (e.g. the EMA average).
    Returns:
        the directory.
    """
    weights = state if state is not None else model.state_dict()
    document = {"config": model.config.to_dict(), "metadata": metadata or {}}
    return write_checkpoint(directory, weights, FORMAT_NAME, FORMAT_VERSION, document)


def read_diffusion_config(directory: str | os.PathLike[str]) -> tuple[DiffusionConfig, dict[str, Any]]:
    """The config and metadata of a diffusion checkpoint (format and version checked)."""
    document = read_checkpoint_document(directory, FORMAT_NAME, FORMAT_VERSION, "diffusion checkpoint")
    return DiffusionConfig.from_dict(document["config"]), dict(document.get("metadata") or {})


def load_diffusion(
    directory: str | os.PathLike[str] = DEFAULT_DIFFUSION_DIR, device: str | torch.device = "cpu"
) -> DiffusionModel:
    """Build the model from ``config.json`` and load ``weights.safetensors`` (strict).

    Returns the model in eval mode on ``device``.
    """
    config, _ = read_diffusion_config(directory)
    return load_weights(DiffusionModel(config), directory, "diffusion checkpoint").to(device).eval()
