"""Interpolation in latent and pose space: one part towards another, or a whole shape.

A part is its code ``z`` and its Gaussian ``g``; moving it a fraction ``t`` towards
another part means ``z <- (1 - t) z + t z_ref`` and, for the pose, centre and radii
interpolated linearly and the rotation turned along the geodesic between the two
orientations (slerp of their quaternions). ``(1 - t) a + t b`` rather than
``a + t (b - a)`` so that ``t = 0`` and ``t = 1`` give back exactly ``a`` and ``b``.

Whole shapes (:func:`interpolate_shapes`) are matched part by part through their
labels: the ``k``-th valid part labelled ``leg`` of one shape goes with the ``k``-th
valid ``leg`` of the other. Parts without a partner cross-fade through their validity
at :data:`FADE_AT`: the first shape's unmatched parts are present for ``t < 0.5``,
the second shape's (appended after the first shape's parts) for ``t >= 0.5``, so
every step has the same parts in the same slots.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import attrs
import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.gaussian import Gaussian
from splice_core.geometry import quaternion_to_matrix, slerp_quaternion
from splice_core.op import finite_float
from splice_core.part import Part
from splice_core.shape import PartShape

#: ``t`` at which parts without a partner switch from the first shape's to the second's.
FADE_AT = 0.5
#: Most in-between shapes :func:`interpolation_steps` makes (each is a full shape).
MAX_STEPS = 256


def check_fraction(value: Any, name: str = "t") -> float:
    """``value`` as a float in [0, 1], or :class:`InvalidValueError` naming ``name``."""
    if isinstance(value, bool):
        raise InvalidValueError(f"{name}: expected a number in [0, 1], got {value!r}")
    number = finite_float(name)(value)
    if not 0.0 <= number <= 1.0:
        raise InvalidValueError(f"{name}: must lie in [0, 1], got {number}")
    return number


def _lerp(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    return (1.0 - t) * np.asarray(a, dtype=np.float64) + t * np.asarray(b, dtype=np.float64)


def interpolate_gaussian(a: Gaussian, b: Gaussian, t: float) -> Gaussian:
    """The pose a fraction ``t`` of the way from ``a`` to ``b``.

    Centre (3,) and radii (3,) linearly (radii stay positive: a convex combination of
    positive numbers), rotation (3, 3) by slerp of the quaternions. ``t = 0`` returns
    ``a`` and ``t = 1`` returns ``b`` themselves.
    """
    t = check_fraction(t)
    if t == 0.0:
        return a
    if t == 1.0:
        return b
    rotation = quaternion_to_matrix(slerp_quaternion(a.quaternion, b.quaternion, t))
    return Gaussian(center=_lerp(a.center, b.center, t), radii=_lerp(a.radii, b.radii, t), rotation=rotation)


def interpolate_part(part: Part, towards: Part, t: float, pose: bool = False) -> Part:
    """``part`` with its code (and, with ``pose``, its Gaussian) moved ``t`` towards ``towards``.

    Label, validity, source and name stay ``part``'s. ``t = 0`` returns ``part`` itself
    (so per-part caches stay valid); ``t = 1`` gives ``towards``'s code (and pose) bit
    for bit.

    Raises:
        InvalidValueError: ``t`` outside [0, 1] or not finite, or the codes differ in size.
    """
    t = check_fraction(t)
    if part.z.shape != towards.z.shape:
        raise InvalidValueError(f"latent sizes differ: {part.z.shape[0]} and {towards.z.shape[0]}")
    if t == 0.0:
        return part
    z = _lerp(part.z, towards.z, t).astype(np.float32)
    g = interpolate_gaussian(part.g, towards.g, t) if pose else part.g
    return attrs.evolve(part, z=z, g=g)


@attrs.frozen
class PartMatching:
    """How the valid parts of two shapes pair up by label.

    Attributes:
        pairs: ``(index in a, index in b)``, in order of the index in ``a``.
        only_a: valid parts of ``a`` without a partner.
        only_b: valid parts of ``b`` without a partner.
    """

    pairs: tuple[tuple[int, int], ...]
    only_a: tuple[int, ...]
    only_b: tuple[int, ...]


def match_parts_by_label(a: PartShape, b: PartShape) -> PartMatching:
    """Pair the ``k``-th valid part of each label in ``a`` with the ``k``-th of that label in ``b``.

    Parts without a label (None) pair among themselves the same way.
    """
    by_label: dict[str | None, list[int]] = defaultdict(list)
    for j in b.valid_indices:
        by_label[b.parts[j].label].append(j)
    pairs, only_a = [], []
    for i in a.valid_indices:
        partners = by_label.get(a.parts[i].label)
        if partners:
            pairs.append((i, partners.pop(0)))
        else:
            only_a.append(i)
    only_b = sorted(j for rest in by_label.values() for j in rest)
    return PartMatching(pairs=tuple(pairs), only_a=tuple(only_a), only_b=tuple(only_b))


def interpolate_shapes(a: PartShape, b: PartShape, t: float) -> PartShape:
    """The shape a fraction ``t`` of the way from ``a`` to ``b``.

    Matched parts (:func:`match_parts_by_label`) get code and pose interpolated. The
    result holds ``a``'s parts in ``a``'s slots (deleted ones stay deleted; unmatched
    ones valid while ``t < FADE_AT``) followed by ``b``'s unmatched parts (valid once
    ``t >= FADE_AT``), so all steps between the same two shapes line up slot by slot.
    Metadata is ``a``'s plus ``interpolation_t``.

    Raises:
        InvalidValueError: ``t`` outside [0, 1], different latent sizes, or no label in
            common (the result would only cross-fade, not interpolate).
    """
    t = check_fraction(t)
    if a.dim_z != b.dim_z:
        raise InvalidValueError(f"interpolate: the shapes have latent sizes {a.dim_z} and {b.dim_z}")
    matching = match_parts_by_label(a, b)
    if not matching.pairs:
        labels_a = sorted({str(p.label) for p in a.parts if p.valid})
        labels_b = sorted({str(p.label) for p in b.parts if p.valid})
        raise InvalidValueError(f"interpolate: the shapes share no part label (first: {labels_a}, second: {labels_b})")
    parts = list(a.parts)
    for i, j in matching.pairs:
        parts[i] = interpolate_part(a.parts[i], b.parts[j], t, pose=True)
    first_present = t < FADE_AT
    for i in matching.only_a:
        parts[i] = attrs.evolve(a.parts[i], valid=first_present)
    parts.extend(attrs.evolve(b.parts[j], valid=not first_present) for j in matching.only_b)
    return PartShape(parts=parts, metadata={**a.metadata, "interpolation_t": repr(t)})


def interpolation_steps(a: PartShape, b: PartShape, steps: int) -> list[PartShape]:
    """``steps + 1`` shapes from ``a`` to ``b`` at ``t = k / steps``, ``k = 0 .. steps``.

    Raises:
        InvalidValueError: ``steps`` not a whole number in 1 .. :data:`MAX_STEPS`, or
            what :func:`interpolate_shapes` raises.
    """
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or not 1 <= steps <= MAX_STEPS:
        raise InvalidValueError(f"steps: expected a whole number in 1..{MAX_STEPS}, got {steps!r}")
    return [interpolate_shapes(a, b, k / steps) for k in range(int(steps) + 1)]
