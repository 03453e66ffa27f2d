"""Sample shapes the package ships (no third-party data); reading them needs no torch.

The encoded samples are made by :mod:`splice_neural.samples`.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.file_format import load_shape
from splice_core.gaussian import Gaussian
from splice_core.part import Part
from splice_core.shape import PartShape

#: name -> (label, box centre, box size) for a hand-laid chair, in the canonical frame
#: (y up, front +z, inside [-0.5, 0.5]^3).
_CHAIR_BOXES = (
    ("seat", (0.0, 0.0, 0.0), (0.5, 0.06, 0.5)),
    ("back", (0.0, 0.27, -0.22), (0.5, 0.48, 0.06)),
    ("leg", (-0.22, -0.25, 0.22), (0.05, 0.44, 0.05)),
    ("leg", (0.22, -0.25, 0.22), (0.05, 0.44, 0.05)),
    ("leg", (-0.22, -0.25, -0.22), (0.05, 0.44, 0.05)),
    ("leg", (0.22, -0.25, -0.22), (0.05, 0.44, 0.05)),
)

BUNDLED = ("chair",)
#: The procedural shape each bundled sample is encoded from: name -> (category, seed).
SAMPLE_SOURCES = {"chair": ("chair", 10)}


def bundled_sample_path(name: str) -> Any:
    """Where bundled sample ``name`` lives inside the installed package (a Traversable)."""
    return resources.files("splice_core").joinpath("assets", "samples", f"{name}.shape.npz")


def box_gaussian(center: tuple[float, ...], size: tuple[float, ...]) -> Gaussian:
    """The Gaussian with a solid axis-aligned box's mean and covariance (σ = side / √12)."""
    return Gaussian(center=center, radii=np.asarray(size) / np.sqrt(12.0), rotation=np.eye(3))


def geometric_chair(dim_z: int = 128, seed: int = 0) -> PartShape:
    """A six-part chair whose poses are exact box Gaussians and whose codes are seeded noise.

    Good for geometric edits and tests; decode it only with a network trained on codes
    of this kind (see :func:`sample_shape` for the encoded one).
    """
    rng = np.random.default_rng(seed)
    parts = [
        Part(z=rng.standard_normal(dim_z).astype(np.float32), g=box_gaussian(c, s), label=label)
        for label, c, s in _CHAIR_BOXES
    ]
    return PartShape(parts=parts, metadata={"name": "geometric-chair", "category": "chair"})


def sample_shape(name: str = "chair") -> PartShape:
    """A bundled sample shape.

    Uses the encoded sample in ``splice_core/assets/samples/<name>.shape.npz`` when the
    package ships one (encoded by the default checkpoint), else the geometric chair.
    """
    if name not in BUNDLED:
        raise InvalidValueError(f"unknown sample {name!r}; bundled samples: {list(BUNDLED)}")
    asset = bundled_sample_path(name)
    if asset.is_file():
        with resources.as_file(asset) as path:
            return load_shape(path)
    return geometric_chair()
