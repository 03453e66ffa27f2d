"""Where the checkpoints the package ships live (one place for every asset path).

``splice_neural/assets/checkpoints/default`` holds the autoencoder, ``.../diffusion``
the diffusion model; the bundled sample shapes are the core's
(:func:`splice_core.samples.bundled_sample_path`).
"""

from __future__ import annotations

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
#: The shipped autoencoder (part encoder + decoder): safetensors weights + JSON config.
DEFAULT_CHECKPOINT_DIR = ASSETS_DIR / "checkpoints" / "default"
#: The shipped diffusion model, trained on the codes of :data:`DEFAULT_CHECKPOINT_DIR`.
DEFAULT_DIFFUSION_DIR = ASSETS_DIR / "checkpoints" / "diffusion"
