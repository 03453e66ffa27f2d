"""``move``: translate parts."""

from __future__ import annotations

import attrs

from splice_core.op import OpContext, Operation, parts_field, vector3
from splice_core.selection import select_parts
from splice_core.shape import PartShape


@attrs.frozen
class MoveOp(Operation):
    """Translate the selected parts by ``offset``."""

    name = "move"
    summary = "translate parts by an offset"

    parts: tuple = parts_field()
    offset: tuple = attrs.field(converter=vector3("offset"), metadata={"help": "translation (dx, dy, dz)"})

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        indices = select_parts(shape, self.parts)
        return shape.replace_parts(
            {i: shape.parts[i].with_pose(shape.parts[i].g.translated(self.offset)) for i in indices}
        )
