"""Update a mesh after an edit by re-evaluating only where the field can have changed.

An edit replaces some parts (moved, rotated, scaled, copied, deleted, mixed in) and
shares the rest with the shape before it (parts are immutable, so "unchanged" is object
identity). The decoder's attention carries a learned Gaussian distance bias
(``attention_gaussian_bias``): part ``i``'s weight at ``x`` falls like
``exp(-w d_i(x)^2)`` with the Mahalanobis distance ``d_i`` to its Gaussian. So the
field can only change materially near the replaced parts, before and after the edit.

The stale region is the union, over every replaced part (old and new versions), of its
ellipsoid grown to radii ``scale * r + margin`` (``r`` the Gaussian's standard
deviations): ``scale`` covers the decay of the attention bias, ``margin`` (world units)
keeps thin parts' regions from collapsing to slivers. Every sample outside it keeps its
previous logit; inside it the sampler runs as usual (coarse-to-fine decisions included).

The error bound is empirical, not analytic: softmax attention renormalises over all
parts, so a far-away sample still moves by the removed part's residual weight there.
``benchmarks/meshing.py`` measures, against a full re-decode, the largest logit change
outside the stale region, how many grid samples change sign, and the IoU of the two
meshes' volumes. Without the Gaussian bias (the paper's plain decoder) attention is not
local and an update is only approximate: use a full decode there
(the backend's ``attention_is_local``).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from splice_core.gaussian import Gaussian
from splice_core.part import Part
from splice_core.shape import PartShape
from splice_neural.meshing.corner_grid import GridSpec

#: Grown ellipsoid radii are ``DEFAULT_SCALE * r + DEFAULT_MARGIN``.
DEFAULT_SCALE = 3.0
DEFAULT_MARGIN = 0.06


def replaced_parts(before: PartShape, after: PartShape) -> tuple[list[Part], list[Part]]:
    """Valid parts of ``before`` that ``after`` no longer shares, and valid parts new in ``after``.

    Parts are compared by identity: an edit shares the parts it leaves alone.
    """
    old = [p for p in before.parts if p.valid]
    new = [p for p in after.parts if p.valid]
    old_ids = {id(p) for p in old}
    new_ids = {id(p) for p in new}
    return [p for p in old if id(p) not in new_ids], [p for p in new if id(p) not in old_ids]


def ellipsoid_mask(
    spec: GridSpec, gaussian: Gaussian, scale: float = DEFAULT_SCALE, margin: float = DEFAULT_MARGIN
) -> np.ndarray:
    """Samples of ``spec`` inside the Gaussian's ellipsoid with radii ``scale * r + margin``.

    Only the ellipsoid's bounding box is visited, so the cost is its volume, not the grid's.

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


def stale_region(
    spec: GridSpec,
    parts: Iterable[Part],
    scale: float = DEFAULT_SCALE,
    margin: float = DEFAULT_MARGIN,
) -> np.ndarray:
    """``spec.shape`` bool: samples within reach of any of ``parts`` (see module notes)."""
    out = np.zeros(spec.shape, dtype=bool)
    for part in parts:
        out |= ellipsoid_mask(spec, part.g, scale=scale, margin=margin)
    return out


def edit_stale_region(
    spec: GridSpec,
    before: PartShape,
    after: PartShape,
    scale: float = DEFAULT_SCALE,
    margin: float = DEFAULT_MARGIN,
) -> np.ndarray:
    """Where the field of ``after`` may differ from that of ``before`` on grid ``spec``."""
    removed, added = replaced_parts(before, after)
    return stale_region(spec, [*removed, *added], scale=scale, margin=margin)
