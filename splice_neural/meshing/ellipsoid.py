"""Grid samples inside a part's Gaussian ellipsoid, grown by a factor and a margin.

One helper for everything that bounds a part's influence by its Gaussian: the space
the decoder is asked about at all (:mod:`.empty_space`) and the analytic part of the
region an edit can change (:mod:`.incremental`).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from splice_core.gaussian import Gaussian
from splice_neural.meshing.corner_grid import GridSpec


def ellipsoid_mask(spec: GridSpec, gaussian: Gaussian, scale: float, margin: float) -> np.ndarray:
    """Samples of ``spec`` inside the Gaussian's ellipsoid with radii ``scale * r + margin``.

    ``r`` are the Gaussian's standard deviations along its principal axes; ``margin`` is
    in world units, so a very thin part's ellipsoid does not collapse to a sliver. Only
    the ellipsoid's bounding box is visited, so the cost is its volume, not the grid's.

    Returns:
        ``spec.shape`` bool.
    """
    radii = scale * gaussian.radii + margin
    rotation = gaussian.rotation
    half = np.sqrt((rotation**2) @ (radii**2))  # half-extent of the rotated ellipsoid's box
    lo, step, n = spec.bounds[0], spec.spacing, spec.shape[0]
    first = np.clip(np.floor((gaussian.center - half - lo) / step).astype(int), 0, n - 1)
    last = np.clip(np.ceil((gaussian.center + half - lo) / step).astype(int), 0, n - 1)
    out = np.zeros(spec.shape, dtype=bool)
    axes = [lo[k] + step[k] * np.arange(first[k], last[k] + 1) for k in range(3)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1) - gaussian.center
    local = points @ rotation / radii
    inside = np.einsum("...k,...k->...", local, local) <= 1.0
    out[first[0] : last[0] + 1, first[1] : last[1] + 1, first[2] : last[2] + 1] = inside
    return out


def ellipsoids_mask(spec: GridSpec, gaussians: Iterable[Gaussian], scale: float, margin: float) -> np.ndarray:
    """``spec.shape`` bool: samples inside any of the :func:`ellipsoid_mask` ellipsoids."""
    out = np.zeros(spec.shape, dtype=bool)
    for gaussian in gaussians:
        out |= ellipsoid_mask(spec, gaussian, scale=scale, margin=margin)
    return out
