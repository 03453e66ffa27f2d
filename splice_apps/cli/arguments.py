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


#: ``--precision`` when not given: bf16 where the CPU has bf16 units and the checkpoint's
#: measured sign-flip share allows it (0.032 % on the bundled checkpoint, limit 0.1 %).
DEFAULT_PRECISION = "auto"


def add_precision_option(parser: argparse.ArgumentParser) -> None:
    """``--precision {fp32,bf16,auto}`` (see :mod:`splice_core.precision`)."""
    from splice_core.precision import MAX_BF16_SIGN_FLIP_RATE, PRECISIONS

    parser.add_argument(
        "--precision",
        choices=PRECISIONS,
        default=DEFAULT_PRECISION,
        # argparse %-formats help texts: the percent sign is doubled.
        help=f"decoder arithmetic: fp32, bf16, or auto (default: bf16 where the CPU has AMX/AVX-512-BF16 and "
        f"the checkpoint's measured bf16 sign flips are at most {MAX_BF16_SIGN_FLIP_RATE * 100:g}%% of grid "
        "points, else fp32)",
    )
