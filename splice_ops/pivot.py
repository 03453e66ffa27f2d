"""Where a rotation or a scale is centred: shared by ``rotate`` and ``scale``."""

from __future__ import annotations

from typing import Any

import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.op import vector3
from splice_core.shape import PartShape

#: Each part about its own centre.
EACH = "center"
#: All selected parts about the mean of their centres (they move as a group).
GROUP = "group"


def convert_pivot(value: Any) -> str | tuple[float, float, float]:
    """``"center"``, ``"group"`` or a point (3 finite numbers)."""
    if isinstance(value, str):
        if value in (EACH, GROUP):
            return value
        raise InvalidValueError(f"pivot: expected 'center', 'group' or 3 numbers, got {value!r}")
    return vector3("pivot")(value)


def pivot_points(shape: PartShape, indices: tuple[int, ...], pivot: str | tuple[float, ...]) -> dict[int, np.ndarray]:
    """Pivot (3,) per selected part index."""
    if pivot == EACH:
        return {i: shape.parts[i].g.center for i in indices}
    if pivot == GROUP:
        centre = np.mean([shape.parts[i].g.center for i in indices], axis=0)
        return {i: centre for i in indices}
    point = np.asarray(pivot, dtype=np.float64)
    return {i: point for i in indices}
