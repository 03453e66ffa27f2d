"""Argument types the commands share."""

from __future__ import annotations

import argparse


def resolution(text: str) -> int:
    """``--resolution``: a whole number of grid cells per axis, 8 to the meshing cap."""
    from splice_neural.meshing.corner_grid import MAX_RESOLUTION

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 8 <= value <= MAX_RESOLUTION:
        raise argparse.ArgumentTypeError(f"expected 8 to {MAX_RESOLUTION} cells per axis, got {value}")
    return value
