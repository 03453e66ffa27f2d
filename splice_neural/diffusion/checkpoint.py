"""Diffusion checkpoints: ``weights.safetensors`` + ``config.json``, never pickles.

``config.json`` is ``{"format": "splice-diffusion", "version": 1, "config": {...},
"metadata": {...}}``. Both files are written atomically, the weights first, so a reader
never sees a config without its weights.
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
from splice_neural.bundled import DEFAULT_DIFFUSION_DIR
from splice_neural.diffusion.config import DiffusionConfig
from splice_neural.diffusion.model import DiffusionModel

WEIGHTS_FILE = "weights.safetensors"
CONFIG_FILE = "config.json"
FORMAT_NAME = "splice-diffusion"
FORMAT_VERSION = 1
#: Budget for the shipped weights file.
MAX_WEIGHTS_BYTES = 25 * 1024 * 1024


def state_blob(state: dict[str, torch.Tensor], kind: str) -> bytes:
    """Serialise a flat tensor dict with safetensors (contiguous CPU copies)."""
    tensors = {k: v.detach().to("cpu").contiguous() for k, v in state.items()}
    return save(tensors, metadata={"format": kind, "version": str(FORMAT_VERSION)})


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
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    weights = state if state is not None else model.state_dict()
    blob = state_blob({k: v.to(torch.float32) for k, v in weights.items()}, FORMAT_NAME)
    write_atomic(directory / WEIGHTS_FILE, lambda file: file.write(blob))
    document = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "config": model.config.to_dict(),
        "metadata": metadata or {},
    }
    write_text_atomic(directory / CONFIG_FILE, json.dumps(document, indent=2, sort_keys=True) + "\n")
    return directory


def read_diffusion_config(directory: str | os.PathLike[str]) -> tuple[DiffusionConfig, dict[str, Any]]:
    """The config and metadata of a diffusion checkpoint (format and version checked)."""
    path = Path(directory) / CONFIG_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {CONFIG_FILE} in diffusion checkpoint directory {directory}")
    document = json.loads(path.read_text(encoding="utf-8"))
    if document.get("format") != FORMAT_NAME:
        raise InvalidValueError(f"{path}: not a SPLICE diffusion checkpoint (format={document.get('format')!r})")
    if document.get("version") != FORMAT_VERSION:
        raise InvalidValueError(f"{path}: unsupported diffusion checkpoint version {document.get('version')!r}")
    return DiffusionConfig.from_dict(document["config"]), dict(document.get("metadata") or {})


def load_diffusion(
    directory: str | os.PathLike[str] = DEFAULT_DIFFUSION_DIR, device: str | torch.device = "cpu"
) -> DiffusionModel:
    """Build the model from ``config.json`` and load ``weights.safetensors`` (strict).

    Returns the model in eval mode on ``device``.
    """
    config, _ = read_diffusion_config(directory)
    weights_path = Path(directory) / WEIGHTS_FILE
    if not weights_path.is_file():
        raise FileNotFoundError(f"no {WEIGHTS_FILE} in diffusion checkpoint directory {directory}")
    model = DiffusionModel(config)
    model.load_state_dict(load_file(str(weights_path), device="cpu"), strict=True)
    return model.to(device).eval()
