"""Analytic fields with known geometry and parts, for tests and benchmarks.

A field here is a union of primitives, each one part. Per-part logits are
``-sdf / width`` (positive inside; ``width`` is the distance over which the logit
changes by one, i.e. the softness of the occupancy edge). The union's logit is the
maximum over parts, and the part weights are a softmax over the per-part logits, so
the argmax is the part whose surface is nearest (inside: most deeply inside).
"""

from __future__ import annotations

from collections.abc import Sequence

import attrs
import numpy as np

from splice_core.errors import InvalidValueError

_AXES = {"x": 0, "y": 1, "z": 2}


def _vec3(value: object) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidValueError(f"expected a finite 3-vector, got {value!r}")
    return arr


def _rounded_max(*q: np.ndarray) -> np.ndarray:
    """Exact SDF of an intersection of slabs from per-axis excesses ``q`` (each (N,)):
    Euclidean length of the positive parts outside, the largest excess inside."""
    outside = np.sqrt(sum(np.maximum(v, 0.0) ** 2 for v in q))
    return outside + np.minimum(np.maximum.reduce(q), 0.0)


@attrs.frozen(eq=False)
class Sphere:
    """Ball of ``radius`` around ``center`` (3,)."""

    center: np.ndarray = attrs.field(converter=_vec3)
    radius: float = attrs.field(converter=float)

    def sdf(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points -> (N,) float64 signed distance (negative inside)."""
        return np.linalg.norm(points - self.center, axis=1) - self.radius


@attrs.frozen(eq=False)
class Box:
    """Axis-aligned box with ``center`` (3,) and ``half_extents`` (3,)."""

    center: np.ndarray = attrs.field(converter=_vec3)
    half_extents: np.ndarray = attrs.field(converter=_vec3)

    def sdf(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points -> (N,) float64 signed distance (negative inside)."""
        q = np.abs(points - self.center) - self.half_extents
        return _rounded_max(q[:, 0], q[:, 1], q[:, 2])


@attrs.frozen(eq=False)
class Cylinder:
    """Capped cylinder: ``center`` (3,), ``radius``, ``half_height``, ``axis`` in x/y/z."""

    center: np.ndarray = attrs.field(converter=_vec3)
    radius: float = attrs.field(converter=float)
    half_height: float = attrs.field(converter=float)
    axis: str = attrs.field(default="y", validator=attrs.validators.in_(tuple(_AXES)))

    def sdf(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points -> (N,) float64 signed distance (negative inside)."""
        a = _AXES[self.axis]
        b, c = (i for i in range(3) if i != a)
        d = points - self.center
        radial = np.sqrt(d[:, b] ** 2 + d[:, c] ** 2) - self.radius
        along = np.abs(d[:, a]) - self.half_height
        return _rounded_max(radial, along)


Primitive = Sphere | Box | Cylinder


@attrs.frozen(eq=False)
class UnionField:
    """A :data:`~splice_neural.meshing.field.FieldFn`: union of primitives, one part each.

    Attributes:
        parts: the primitives; part ``i`` is ``parts[i]``.
        width: world units per logit (edge softness), > 0.
    """

    parts: tuple[Primitive, ...] = attrs.field(converter=tuple)
    width: float = attrs.field(converter=float)

    @width.validator
    def _check_width(self, _attribute: attrs.Attribute, value: float) -> None:
        if not value > 0:
            raise InvalidValueError(f"width must be > 0, got {value!r}")

    def part_logits(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points -> (N, P) float64 per-part logits ``-sdf / width``."""
        pts = np.asarray(points, dtype=np.float64)
        return np.stack([-p.sdf(pts) for p in self.parts], axis=1) / self.width

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) float32 -> logits (N,) float32, part weights (N, P) float32 (softmax)."""
        per_part = self.part_logits(points)
        logits = per_part.max(axis=1)
        shifted = np.exp(per_part - logits[:, None])
        weights = shifted / shifted.sum(axis=1, keepdims=True)
        return logits.astype(np.float32), weights.astype(np.float32)


def chair_field(
    width: float,
    *,
    leg_radius: float = 0.0129,
    slat_thickness: float = 0.0172,
    n_slats: int = 3,
) -> UnionField:
    """A chair-like field (y up): seat, four thin legs, two back posts, thin slats.

    Defaults make legs 1.5 and slats 2 samples thick at 128 cells over [-0.55, 0.55].

    Args:
        width: world units per logit.
        leg_radius: radius of the four legs.
        slat_thickness: thickness (z) of each horizontal back slat.
        n_slats: number of slats.
    Returns:
        :class:`UnionField` with parts ``seat, leg x4, post x2, slat x n_slats``.
    """
    parts: list[Primitive] = [Box(center=(0.0, 0.0, 0.0), half_extents=(0.3, 0.03, 0.3))]
    for x in (-0.26, 0.26):
        for z in (-0.26, 0.26):
            parts.append(Cylinder(center=(x, -0.245, z), radius=leg_radius, half_height=0.215))
    for x in (-0.27, 0.27):
        parts.append(Box(center=(x, 0.24, -0.27), half_extents=(0.025, 0.21, 0.02)))
    for y in np.linspace(0.12, 0.40, n_slats):
        parts.append(Box(center=(0.0, float(y), -0.27), half_extents=(0.25, 0.025, slat_thickness / 2)))
    return UnionField(parts=parts, width=width)


def union_of(parts: Sequence[Primitive], width: float) -> UnionField:
    """Shorthand for ``UnionField(parts=tuple(parts), width=width)``."""
    return UnionField(parts=tuple(parts), width=width)
