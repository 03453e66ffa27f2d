"""Procedural part-segmented shapes: seeded, deterministic chairs, tables, airplanes, lamps.

Every shape is a :class:`~splice_neural.data.segmented_mesh.SegmentedMesh` in the
canonical frame: y up, the object facing +z (a chair's back at -z, an airplane's nose
at +z), centred at its bounding-box centre, longest bbox side exactly 1.0. Each part
(every leg, slat, wheel, wing, engine, ...) is its own entry in ``part_labels`` and is
a union of closed, outward-oriented, watertight pieces; parts may touch or overlap,
and so may pieces of one part (inside a part = inside any of its pieces, so use a
winding-number or per-piece test rather than ray parity on a whole part).

Example:
    >>> from splice_neural.data.procedural import generate
    >>> chair = generate("chair", seed=7)
    >>> chair.part_labels[0]
    'seat'

Each category lives in its own module with a ``sample_params(rng)`` function (all
randomness) and a ``build(params)`` function (pure geometry).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from types import MappingProxyType
from typing import Any

import numpy as np

from splice_core.errors import InvalidValueError
from splice_neural.data.procedural import airplane, chair, lamp, table
from splice_neural.data.procedural._assembly import MeshPart, assemble
from splice_neural.data.procedural._sampling import MIN_THICKNESS, category_rng
from splice_neural.data.segmented_mesh import SegmentedMesh

__all__ = ["CATEGORIES", "MIN_THICKNESS", "generate", "generate_many"]

CATEGORIES: tuple[str, ...] = ("chair", "table", "airplane", "lamp")

_Sampler = Callable[[np.random.Generator], Any]
_Builder = Callable[[Any], list[MeshPart]]

_MODULES: MappingProxyType[str, tuple[_Sampler, _Builder]] = MappingProxyType(
    {
        "chair": (chair.sample_params, chair.build),
        "table": (table.sample_params, table.build),
        "airplane": (airplane.sample_params, airplane.build),
        "lamp": (lamp.sample_params, lamp.build),
    }
)


def generate(category: str, seed: int) -> SegmentedMesh:
    """Generate one part-segmented shape.

    Args:
        category: one of :data:`CATEGORIES`.
        seed: non-negative integer; the same ``(category, seed)`` always gives the
            same shape, and different categories use independent random streams.

    Returns:
        A :class:`SegmentedMesh` with ``source == f"procedural:{category}:{seed}"``.

    Raises:
        ValueError: unknown category, or a negative / non-integer seed.
    """
    if category not in _MODULES:
        raise InvalidValueError(f"unknown category {category!r}; known categories: {', '.join(CATEGORIES)}")
    sample, build = _MODULES[category]
    params = sample(category_rng(category, seed))
    return assemble(build(params), category, f"procedural:{category}:{int(seed)}")


def generate_many(category: str | None, n: int, start_seed: int = 0) -> Iterator[SegmentedMesh]:
    """Yield ``n`` shapes with seeds ``start_seed, start_seed + 1, ...``.

    Args:
        category: one of :data:`CATEGORIES`, or ``None`` to cycle through all of them
            (shape ``i`` has category ``CATEGORIES[i % len(CATEGORIES)]`` and seed
            ``start_seed + i``).
        n: number of shapes (>= 0).
        start_seed: seed of the first shape.
    """
    if n < 0:
        raise InvalidValueError(f"n must be >= 0, got {n}")
    if category is not None and category not in _MODULES:
        raise InvalidValueError(f"unknown category {category!r}; known categories: {', '.join(CATEGORIES)}")
    names = itertools.cycle(CATEGORIES) if category is None else itertools.repeat(category)
    # Arguments are checked above, when called, not at the first ``next()``.
    return (generate(name, start_seed + i) for i, name in zip(range(n), names, strict=False))
