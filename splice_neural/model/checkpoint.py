"""Checkpoint I/O: ``weights.safetensors`` + ``config.json``, never pickles.

A checkpoint directory holds

* ``weights.safetensors`` — the model's state dict (float32);
* ``config.json`` — ``{"format": "splice-checkpoint", "version": 1, "model": {...},
  "train": {...} | null, "metadata": {...}}``.

Both are written atomically (temporary file, fsync, rename), the weights first, so a
reader never sees a config without its weights.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save

from splice_core.atomic import write_atomic, write_text_atomic
from splice_core.errors import InvalidValueError
from splice_neural.bundled import DEFAULT_CHECKPOINT_DIR
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel

WEIGHTS_FILE = "weights.safetensors"
CONFIG_FILE = "config.json"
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
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to("cpu", torch.float32).contiguous() for k, v in model.state_dict().items()}
    blob = save(state, metadata={"format": FORMAT_NAME, "version": str(FORMAT_VERSION)})
    write_atomic(directory / WEIGHTS_FILE, lambda file: file.write(blob))
    document = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "model": model_config.to_dict(),
        "train": train_dict,
        "metadata": metadata or {},
    }
    write_text_atomic(directory / CONFIG_FILE, json.dumps(document, indent=2, sort_keys=True) + "\n")
    for name in (WEIGHTS_FILE, CONFIG_FILE):
        (directory / name).chmod(0o644)  # temporary files are created 0600
    return directory


def read_checkpoint_config(directory: str | os.PathLike[str]) -> dict[str, Any]:
    """The parsed ``config.json`` of a checkpoint (validated format and version)."""
    path = Path(directory) / CONFIG_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {CONFIG_FILE} in checkpoint directory {directory}")
    document = json.loads(path.read_text(encoding="utf-8"))
    if document.get("format") != FORMAT_NAME:
        raise InvalidValueError(f"{path}: not a SPLICE checkpoint (format={document.get('format')!r})")
    if document.get("version") != FORMAT_VERSION:
        raise InvalidValueError(f"{path}: unsupported checkpoint version {document.get('version')!r}")
    return document


def load_checkpoint(
    directory: str | os.PathLike[str] = DEFAULT_CHECKPOINT_DIR, device: str | torch.device = "cpu"
) -> SpliceModel:
    """Build the model from ``config.json`` and load ``weights.safetensors`` (strict).

    Returns the model in eval mode on ``device``.
    """
    document = read_checkpoint_config(directory)
    model = SpliceModel(ModelConfig.from_dict(document["model"]))
    weights_path = Path(directory) / WEIGHTS_FILE
    if not weights_path.is_file():
        raise FileNotFoundError(f"no {WEIGHTS_FILE} in checkpoint directory {directory}")
    state = load_file(str(weights_path), device="cpu")
    model.load_state_dict(state, strict=True)
    return model.to(device).eval()
