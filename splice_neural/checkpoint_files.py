"""The on-disk form every SPLICE checkpoint shares: ``weights.safetensors`` + ``config.json``.

The autoencoder (:mod:`splice_neural.model.checkpoint`) and the diffusion model
(:mod:`splice_neural.diffusion.checkpoint`) differ only in their format name and in
what their JSON document holds. Weights are float32 safetensors (never a pickle), both
files are written atomically (weights first, so a config always has its weights) and
left world-readable; reading checks the format name and version and names the file
when anything is wrong.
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

WEIGHTS_FILE = "weights.safetensors"
CONFIG_FILE = "config.json"


def state_blob(state: dict[str, torch.Tensor], format_name: str, version: int) -> bytes:
    """Serialise a flat tensor dict with safetensors (contiguous CPU copies, dtypes kept)."""
    tensors = {k: v.detach().to("cpu").contiguous() for k, v in state.items()}
    return save(tensors, metadata={"format": format_name, "version": str(version)})


def write_checkpoint(
    directory: str | os.PathLike[str],
    state: dict[str, torch.Tensor],
    format_name: str,
    version: int,
    document: dict[str, Any],
) -> Path:
    """Write ``state`` (as float32) and ``{"format", "version", **document}`` into ``directory`` (created)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    blob = state_blob({k: v.to(torch.float32) for k, v in state.items()}, format_name, version)
    write_atomic(directory / WEIGHTS_FILE, lambda file: file.write(blob))
    text = json.dumps({"format": format_name, "version": version, **document}, indent=2, sort_keys=True) + "\n"
    write_text_atomic(directory / CONFIG_FILE, text)
    for name in (WEIGHTS_FILE, CONFIG_FILE):
        (directory / name).chmod(0o644)  # temporary files are created 0600
    return directory


def read_checkpoint_document(
    directory: str | os.PathLike[str], format_name: str, version: int, what: str
) -> dict[str, Any]:
    """The parsed ``config.json`` of a ``what`` checkpoint, format and version checked.

    Raises:
        FileNotFoundError: no config file; InvalidValueError: unreadable or foreign file.
    """
    path = Path(directory) / CONFIG_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {CONFIG_FILE} in {what} directory {directory}")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as error:
        raise InvalidValueError(f"{path}: not readable as JSON ({error})") from error
    if not isinstance(document, dict) or document.get("format") != format_name:
        found = document.get("format") if isinstance(document, dict) else None
        raise InvalidValueError(f"{path}: not a SPLICE {what} (format={found!r})")
    if document.get("version") != version:
        raise InvalidValueError(f"{path}: unsupported {what} version {document.get('version')!r}")
    return document


def load_weights(model: torch.nn.Module, directory: str | os.PathLike[str], what: str) -> torch.nn.Module:
    """Load ``directory/weights.safetensors`` into ``model`` (strict: every name must match)."""
    weights_path = Path(directory) / WEIGHTS_FILE
    if not weights_path.is_file():
        raise FileNotFoundError(f"no {WEIGHTS_FILE} in {what} directory {directory}")
    model.load_state_dict(load_file(str(weights_path), device="cpu"), strict=True)
    return model
