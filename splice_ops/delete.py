"""``delete``: mark parts invalid (indices stay stable; see ``PartShape.compact``)."""

from __future__ import annotations

import attrs

from splice_core.op import OpContext, Operation, parts_field
from splice_core.selection import select_parts
from splice_core.shape import PartShape


@attrs.frozen
class DeleteOp(Operation):
    """Mark the selected parts invalid; they are no longer decoded."""

    name = "delete"
    summary = "remove parts (marked invalid; indices of the others do not change)"

    parts: tuple = parts_field()

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        indices = select_parts(shape, self.parts)
        return shape.replace_parts({i: attrs.evolve(shape.parts[i], valid=False) for i in indices})
