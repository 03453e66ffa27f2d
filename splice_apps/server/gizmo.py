"""Turn one finished gizmo drag into one edit: (op name, parameters), or nothing.

The browser attaches its transform gizmo to a pivot at the selected part's centre,
oriented along the part's principal axes, and sends the pivot's change when the drag
ends. Each gizmo mode maps to one built-in op, so a whole drag is one history entry:

* ``translate``: ``move`` by the pivot's world offset;
* ``rotate``: ``rotate`` by the world-frame quaternion ``q_after * q_before⁻¹`` about
  the part's centre (the pivot rotates about its own position);
* ``scale``: ``scale`` by the pivot's per-axis factors in the part's own axes
  (``frame="part"``), as the gizmo scales in the pivot's local frame.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from splice_core.errors import InvalidValueError
from splice_ops.move import MoveOp
from splice_ops.rotate import RotateOp
from splice_ops.scale import ScaleOp

MODES = ("translate", "rotate", "scale")
#: Changes smaller than these are a click on the gizmo, not an edit.
MIN_OFFSET = 1e-6
MIN_ANGLE_RADIANS = 1e-5
MIN_SCALE_CHANGE = 1e-5
#: Scale factors are clamped to this range (the gizmo can cross zero; ``scale`` needs > 0).
SCALE_LIMITS = (0.05, 20.0)


def _numbers(name: str, value: Any, size: int) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"{name}: expected {size} numbers, got {value!r}") from error
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise InvalidValueError(f"{name}: expected {size} finite numbers, got {value!r}")
    return array


def gizmo_edit(mode: str, part: int, delta: Mapping[str, Sequence[float]]) -> tuple[str, dict[str, Any]] | None:
    """The edit one gizmo drag stands for.

    Args:
        mode: ``translate``, ``rotate`` or ``scale``.
        part: index of the part the gizmo is attached to.
        delta: ``{"offset": (3,)}``, ``{"quaternion": (w, x, y, z)}`` or ``{"factors": (3,)}``.
    Returns:
        ``(op name, parameters)`` for :meth:`splice_core.Editor.apply`, or None when the
        drag changed (next to) nothing.
    Raises:
        InvalidValueError: unknown mode, or a missing or malformed delta.
    """
    if mode not in MODES:
        raise InvalidValueError(f"gizmo mode must be one of {list(MODES)}, got {mode!r}")
    if isinstance(part, bool) or not isinstance(part, int | np.integer):
        raise InvalidValueError(f"gizmo part must be a part index, got {part!r}")
    key = {"translate": "offset", "rotate": "quaternion", "scale": "factors"}[mode]
    if key not in delta:
        raise InvalidValueError(f"gizmo {mode}: missing {key!r}")
    parts = [int(part)]
    if mode == "translate":
        offset = _numbers("offset", delta[key], 3)
        if np.linalg.norm(offset) < MIN_OFFSET:
            return None
        return MoveOp.name, {"parts": parts, "offset": offset.tolist()}
    if mode == "rotate":
        quaternion = _numbers("quaternion", delta[key], 4)
        norm = np.linalg.norm(quaternion)
        if norm < 1e-12:
            raise InvalidValueError("quaternion: must not be all zeros")
        quaternion = quaternion / norm
        if quaternion[0] < 0:
            quaternion = -quaternion
        if 2.0 * np.arccos(min(1.0, quaternion[0])) < MIN_ANGLE_RADIANS:
            return None
        return RotateOp.name, {"parts": parts, "quaternion": quaternion.tolist(), "pivot": "center"}
    factors = np.clip(_numbers("factors", delta[key], 3), *SCALE_LIMITS)
    if np.max(np.abs(factors - 1.0)) < MIN_SCALE_CHANGE:
        return None
    return ScaleOp.name, {"parts": parts, "factors": factors.tolist(), "frame": "part"}
