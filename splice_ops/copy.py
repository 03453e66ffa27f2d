"""``copy``: duplicate parts, placing the copies at an offset."""

from __future__ import annotations

import attrs

from splice_core.op import OpContext, Operation, parts_field, vector3
from splice_core.selection import select_parts
from splice_core.shape import PartShape


@attrs.frozen
class CopyOp(Operation):
    """Append a copy of each selected part, moved by ``offset``.

    Copies go to the end of the part list in selection order, keep their label, and
    share the latent code of the original.
    """

    name = "copy"
    summary = "duplicate parts at an offset (copies are appended)"

    parts: tuple = parts_field()
    offset: tuple = attrs.field(
        default=(0.0, 0.0, 0.0), converter=vector3("offset"), metadata={"help": "where the copy goes, relative"}
    )

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        indices = select_parts(shape, self.parts)
        return shape.append_parts([shape.parts[i].with_pose(shape.parts[i].g.translated(self.offset)) for i in indices])
