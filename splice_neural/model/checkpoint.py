"""Checkpoint I/O: ``weights.safetensors`` + ``config.json``, never pickles.

A checkpoint directory holds

* ``weights.safetensors`` — the model's state dict (float32);
* ``config.json`` — ``{"format": "splice-checkpoint", "version": 1, "model": {...},
  "train": {...} | null, "metadata": {...}}``.

Both are written atomically (temporary file, fsync, rename), the weights first, so a
reader never sees a config without its weights.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from splice_core.errors import InvalidValueError
from splice_neural.bundled import DEFAULT_CHECKPOINT_DIR
from splice_neural.checkpoint_files import (
    load_weights,
    read_checkpoint_document,
    write_checkpoint,
)
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel

FORMAT_NAME = "splice-checkpoint"
FORMAT_VERSION = 1


def _model_config_of(config: Any) -> tuple[ModelConfig, dict[str, Any] | None]:
    """Accept a ModelConfig or a training config with a ``.model`` ModelConfig."""
    if isinstance(config, ModelConfig):
        return config, None
    model_config = getattr(config, "model", None)
    if isinstance(model_config, ModelConfig) and hasattr(config, "to_dict"):
        return model_config, config.to_dict()
    raise TypeError(f"config must be a ModelConfig or have a .model ModelConfig, got {type(config)}")


def save_checkpoint(
    model: SpliceModel,
    config: Any,
    directory: str | os.PathLike[str],
    metadata: dict[str, Any] | None = None,
) -> Path:
    """Write ``model``'s weights and ``config`` to ``directory`` (created if needed).

    Args:
        model: the network (a DDP wrapper's ``.module`` too).
        config: its :class:`ModelConfig`, or a training config whose ``.model`` is one
            (then the whole training config is stored under ``"train"``).
        directory: target directory.
        metadata: extra JSON-able facts (step, metrics, ...), stored in config.json.
    Returns:
        the directory.
    """
    model_config, train_dict = _model_config_of(config)
    if model_config != model.config:
        raise InvalidValueError("config.model does not match the model's own config")
    document = {"model": model_config.to_dict(), "train": train_dict, "metadata": metadata or {}}
    return write_checkpoint(directory, model.state_dict(), FORMAT_NAME, FORMAT_VERSION, document)


def read_checkpoint_config(directory: str | os.PathLike[str]) -> dict[str, Any]:
    """The parsed ``config.json`` of a checkpoint (validated format and version)."""
    return read_checkpoint_document(directory, FORMAT_NAME, FORMAT_VERSION, "checkpoint")


def load_checkpoint(
    directory: str | os.PathLike[str] = DEFAULT_CHECKPOINT_DIR, device: str | torch.device = "cpu"
) -> SpliceModel:
    """Build the model from ``config.json`` and load ``weights.safetensors`` (strict).

    Returns the model in eval mode on ``device``.
    """
    document = read_checkpoint_config(directory)
    model = SpliceModel(ModelConfig.from_dict(document["model"]))
    return load_weights(model, directory, "checkpoint").to(device).eval()
