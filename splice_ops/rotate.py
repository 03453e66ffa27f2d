"""``rotate``: turn parts about their centres, their common centre or a point."""

from __future__ import annotations

import attrs
import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.geometry import axis_angle_to_matrix, quaternion_to_matrix
from splice_core.op import OpContext, Operation, finite_float, parts_field
from splice_core.selection import select_parts
from splice_core.shape import PartShape
from splice_ops.pivot import EACH, convert_pivot, pivot_points


def _optional_numbers(name: str, size: int):
    def convert(value):
        if value is None:
            return None
        try:
            array = np.asarray(value, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as error:
            raise InvalidValueError(f"{name}: expected {size} numbers, got {value!r}") from error
        if array.shape != (size,) or not np.all(np.isfinite(array)):
            raise InvalidValueError(f"{name}: expected {size} finite numbers, got {value!r}")
        if np.linalg.norm(array) < 1e-12:
            raise InvalidValueError(f"{name}: must not be all zeros")
        return tuple(float(v) for v in array)

    return convert


@attrs.frozen
class RotateOp(Operation):
    """Rotate the selected parts, given either ``axis`` + ``degrees`` or a ``quaternion``."""

    name = "rotate"
    summary = "rotate parts (axis + degrees, or quaternion) about a pivot"

    parts: tuple = parts_field()
    axis: tuple | None = attrs.field(
        default=None, converter=_optional_numbers("axis", 3), metadata={"help": "rotation axis (x, y, z)"}
    )
    degrees: float = attrs.field(default=0.0, converter=finite_float("degrees"), metadata={"help": "angle about axis"})
    quaternion: tuple | None = attrs.field(
        default=None,
        converter=_optional_numbers("quaternion", 4),
        metadata={"help": "rotation as (w, x, y, z), instead of axis + degrees"},
    )
    pivot: str | tuple = attrs.field(
        default=EACH,
        converter=convert_pivot,
        metadata={"help": "'center' (each part), 'group' (their mean centre) or a point (x, y, z)", "type": "pivot"},
    )

    def __attrs_post_init__(self) -> None:
        if (self.axis is None) == (self.quaternion is None):
            raise InvalidValueError("rotate: give exactly one of axis (with degrees) or quaternion")
        if self.quaternion is not None and self.degrees != 0.0:
            raise InvalidValueError("rotate: degrees only applies with axis, not with quaternion")

    def matrix(self) -> np.ndarray:
        """(3, 3) the rotation this op applies."""
        if self.quaternion is not None:
            return quaternion_to_matrix(np.asarray(self.quaternion))
        return axis_angle_to_matrix(np.asarray(self.axis), np.deg2rad(self.degrees))

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        indices = select_parts(shape, self.parts)
        rotation = self.matrix()
        pivots = pivot_points(shape, indices, self.pivot)
        return shape.replace_parts(
            {i: shape.parts[i].with_pose(shape.parts[i].g.rotated(rotation, pivots[i])) for i in indices}
        )
