"""Where the checkpoints the package ships live (one place for every asset path).

``splice_neural/assets/checkpoints/default`` holds the autoencoder, ``.../fast`` the
same autoencoder with a distilled, smaller decoder, ``.../diffusion`` the diffusion
model; the bundled sample shapes are the core's
(:func:`splice_core.samples.bundled_sample_path`).
"""

from __future__ import annotations

import os
from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
#: The shipped autoencoder (part encoder + decoder): safetensors weights + JSON config.
DEFAULT_CHECKPOINT_DIR = ASSETS_DIR / "checkpoints" / "default"
#: The shipped diffusion model, trained on the codes of :data:`DEFAULT_CHECKPOINT_DIR`.
DEFAULT_DIFFUSION_DIR = ASSETS_DIR / "checkpoints" / "diffusion"
#: The default autoencoder with a smaller decoder distilled from its own
#: (:mod:`splice_neural.train.distill`): same encoder, same codes, faster decoding.
FAST_CHECKPOINT_DIR = ASSETS_DIR / "checkpoints" / "fast"
#: Names ``--checkpoint`` accepts for the shipped autoencoders.
BUNDLED_CHECKPOINTS = {"default": DEFAULT_CHECKPOINT_DIR, "fast": FAST_CHECKPOINT_DIR}


def resolve_checkpoint(value: str | os.PathLike[str] | None) -> Path:
    """The folder a ``--checkpoint`` value names: None is the default; an existing folder
    is itself; otherwise a bundled name (``default``, ``fast``) is that checkpoint."""
    if value is None:
        return DEFAULT_CHECKPOINT_DIR
    path = Path(value)
    if not path.is_dir() and str(value) in BUNDLED_CHECKPOINTS:
        return BUNDLED_CHECKPOINTS[str(value)]
    return path
