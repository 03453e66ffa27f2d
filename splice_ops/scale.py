"""``scale``: stretch parts along world axes or along their own principal axes."""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np
from scipy.optimize import linear_sum_assignment

from splice_core.errors import InvalidValueError
from splice_core.gaussian import Gaussian
from splice_core.op import OpContext, Operation, parts_field
from splice_core.selection import select_parts
from splice_core.shape import PartShape
from splice_ops.pivot import EACH, convert_pivot, pivot_points

WORLD = "world"
PART = "part"


#: Range of one scale edit's factors: a part can shrink to a thousandth or grow a thousandfold
#: per edit (repeatable); beyond that radii under- or overflow the float32 the networks use.
MIN_FACTOR, MAX_FACTOR = 1e-3, 1e3


def _factors(value: Any) -> tuple[float, float, float]:
    try:
        array = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"factors: expected 1 or 3 numbers, got {value!r}") from error
    if array.shape == (1,):
        array = np.repeat(array, 3)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise InvalidValueError(f"factors: expected 1 or 3 finite numbers, got {value!r}")
    if np.any(array <= 0):
        raise InvalidValueError(f"factors: must be positive (use rotate to mirror), got {array.tolist()}")
    if np.any(array < MIN_FACTOR) or np.any(array > MAX_FACTOR):
        raise InvalidValueError(
            f"factors: each must lie in [{MIN_FACTOR:g}, {MAX_FACTOR:g}] for one edit, got {array.tolist()}"
        )
    return tuple(float(v) for v in array)  # type: ignore[return-value]


def _frame(value: Any) -> str:
    if value not in (WORLD, PART):
        raise InvalidValueError(f"frame: expected 'world' or 'part', got {value!r}")
    return value


def scale_gaussian_world(g: Gaussian, factors: np.ndarray, pivot: np.ndarray) -> Gaussian:
    """Apply ``S = diag(factors)`` about ``pivot`` in world axes.

    The covariance becomes ``S Σ S``. Its principal axes are re-derived by SVD and
    matched to the original axis order and signs, so the six endpoints stay in a
    consistent order (the networks see them in that order).
    """
    center = pivot + factors * (g.center - pivot)
    if np.all(factors == factors[0]):  # uniform: exact, no decomposition noise
        return Gaussian(center=center, radii=g.radii * factors[0], rotation=g.rotation)
    stretched = factors[:, None] * (g.rotation * g.radii[None, :])  # S R diag(r), (3, 3)
    u, singular, _ = np.linalg.svd(stretched)
    reference = stretched / np.linalg.norm(stretched, axis=0, keepdims=True)
    alignment = np.abs(u.T @ reference)  # [new axis, old axis]
    new_axes, old_axes = linear_sum_assignment(-alignment)
    order = np.empty(3, dtype=int)
    order[old_axes] = new_axes  # column k of the result continues old axis k
    rotation = u[:, order].copy()
    radii = singular[order]
    signs = np.sign(np.sum(rotation * reference, axis=0))
    signs[signs == 0] = 1.0
    rotation *= signs
    if np.linalg.det(rotation) < 0:  # keep right-handed: flip the least aligned axis
        worst = int(np.argmin(np.abs(np.sum(rotation * reference, axis=0))))
        rotation[:, worst] *= -1
    return Gaussian(center=center, radii=radii, rotation=rotation)


@attrs.frozen
class ScaleOp(Operation):
    """Scale the selected parts by per-axis ``factors``."""

    name = "scale"
    summary = "scale parts per axis (world or part axes) about a pivot"

    parts: tuple = parts_field()
    factors: tuple = attrs.field(converter=_factors, metadata={"help": "scale (sx, sy, sz) or one number"})
    frame: str = attrs.field(
        default=WORLD, converter=_frame, metadata={"help": "'world' axes, or each part's own principal 'part' axes"}
    )
    pivot: str | tuple = attrs.field(
        default=EACH,
        converter=convert_pivot,
        metadata={"help": "'center' (each part), 'group' (their mean centre) or a point (x, y, z)", "type": "pivot"},
    )

    def __attrs_post_init__(self) -> None:
        if self.frame == PART and self.pivot != EACH:
            raise InvalidValueError("scale: frame='part' scales each part about its own centre; use pivot='center'")

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        indices = select_parts(shape, self.parts)
        factors = np.asarray(self.factors)
        if self.frame == PART:
            return shape.replace_parts(
                {
                    i: shape.parts[i].with_pose(attrs.evolve(shape.parts[i].g, radii=shape.parts[i].g.radii * factors))
                    for i in indices
                }
            )
        pivots = pivot_points(shape, indices, self.pivot)
        return shape.replace_parts(
            {i: shape.parts[i].with_pose(scale_gaussian_world(shape.parts[i].g, factors, pivots[i])) for i in indices}
        )
