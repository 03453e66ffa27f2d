"""Where a part can put surface, from its Gaussian alone.

Two bounds on a part with Gaussian ``g`` (centre ``c``, standard deviations ``r``,
principal axes ``R``):

* the **endpoint ellipsoid**, radii ``ENDPOINT_RADIUS · r``: the ellipsoid through the
  six endpoints the pose mixer embeds the part by (1.75 σ, where a solid box with this
  covariance has its faces: ``√3 σ``). Whether it leaves the decoding box decides
  whether the part has left the space the network was trained on.
* the **reach box**, the box along the part's axes with half-extents
  ``REACH_SIGMAS · r + REACH_MARGIN``. Geometry first: at ``√5 σ ≈ 2.24 σ`` a box
  contains each solid primitive with this covariance, the box (faces at ``√3 σ``), the
  cylinder (radius ``2 σ``, caps at ``√3 σ``) and the ellipsoid (semi-axes ``√5 σ``);
  2.5 σ leaves 10 % over that. Measured: of the surface vertices a checkpoint decodes
  at 64³ for a procedural chair and table (inside the decoding box), the share outside
  every part's box at ``k σ + 0.02`` is, on the default checkpoint, 6.5 % / 2.9 % at
  k = 2.25, 5.2 % / 0.3 % at 2.5 and 3.9 % / 0 % at 3; on the v2 checkpoint 2.9 % / 1.0 %
  already at 1.75 and no less at 3 (what remains lies ≥ 12 σ from every part: floaters).
  The decoder's distance bias gives no tighter bound: its per-head weights
  ``w = softplus(raw)`` are ≈ 0.25 in the shipped checkpoint, so 2.5 σ out a part's
  attention score is only ``w · 2.5² ≈ 1.6`` below its centre's, and a point there
  still attends mostly to the part nearest it. ``REACH_MARGIN`` is about one 64³ voxel,
  so the sample just outside a surface on the box's edge is decoded too.
"""

from __future__ import annotations

import numpy as np

from splice_core.geometry import ENDPOINT_RADIUS
from splice_core.part import Part
from splice_neural.meshing.corner_grid import GridSpec

#: Reach box half-extents are ``REACH_SIGMAS * r + REACH_MARGIN`` (see module notes).
REACH_SIGMAS = 2.5
REACH_MARGIN = 0.02
#: Grid coordinates computed from another origin differ by rounding; this absorbs it.
COORDINATE_TOLERANCE = 1e-9


def endpoint_box(part: Part) -> np.ndarray:
    """(2, 3) world-axis bounding box of ``part``'s endpoint ellipsoid."""
    half = np.sqrt((part.g.rotation**2) @ ((ENDPOINT_RADIUS * part.g.radii) ** 2))
    return np.stack([part.g.center - half, part.g.center + half])


def reach_half_extents(part: Part) -> np.ndarray:
    """(3,) half-extents of ``part``'s reach box along its own axes."""
    return REACH_SIGMAS * part.g.radii + REACH_MARGIN


def reach_box(part: Part) -> np.ndarray:
    """(2, 3) world-axis bounding box of ``part``'s reach box."""
    half = np.abs(part.g.rotation) @ reach_half_extents(part)
    return np.stack([part.g.center - half, part.g.center + half])


def inside(points: np.ndarray, box: np.ndarray) -> np.ndarray:
    """(N,) bool: each of (N, 3) ``points`` lies in the (2, 3) world-axis ``box``."""
    tol = COORDINATE_TOLERANCE
    return np.all((points >= box[0] - tol) & (points <= box[1] + tol), axis=1)


def reach_mask(spec: GridSpec, part: Part) -> np.ndarray:
    """``spec.shape`` bool: the grid samples inside ``part``'s reach box.

    Only the box's world-axis bounding box is visited, so the cost is its volume.
    """
    out = np.zeros(spec.shape, dtype=bool)
    bounds = reach_box(part)
    lo, step, n = spec.bounds[0], spec.spacing, spec.shape[0]
    first = np.clip(np.floor((bounds[0] - lo) / step).astype(int), 0, n - 1)
    last = np.clip(np.ceil((bounds[1] - lo) / step).astype(int), 0, n - 1)
    axes = [lo[k] + step[k] * np.arange(first[k], last[k] + 1) for k in range(3)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1) - part.g.center
    local = np.abs(points @ part.g.rotation)  # coordinates along the part's axes
    hit = np.all(local <= reach_half_extents(part) + COORDINATE_TOLERANCE, axis=-1)
    out[first[0] : last[0] + 1, first[1] : last[1] + 1, first[2] : last[2] + 1] = hit
    return out


def in_box_mask(spec: GridSpec, box: np.ndarray) -> np.ndarray:
    """``spec.shape`` bool: the grid samples inside the (2, 3) world-axis ``box``."""
    tol = COORDINATE_TOLERANCE
    axes = [spec.bounds[0, a] + spec.spacing[a] * np.arange(spec.shape[a]) for a in range(3)]
    hit = [(x >= box[0, a] - tol) & (x <= box[1, a] + tol) for a, x in enumerate(axes)]
    return hit[0][:, None, None] & hit[1][None, :, None] & hit[2][None, None, :]
