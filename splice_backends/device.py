"""Choosing the device a backend runs on."""

from __future__ import annotations

import torch

from splice_core.errors import InvalidValueError


def choose_device(device: str | torch.device | None = None) -> torch.device:
    """``device`` when given (``"cpu"``, ``"cuda"``, ``"cuda:1"``), else CUDA when available, else CPU.

    Raises:
        ValueError: CUDA was asked for but is not available.
    """
    if device is None or device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    chosen = torch.device(device)
    if chosen.type == "cuda" and not torch.cuda.is_available():
        raise InvalidValueError(f"device {str(device)!r} requested but CUDA is not available on this machine")
    return chosen
