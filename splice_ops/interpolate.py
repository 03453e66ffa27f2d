"""``interpolate``: move parts' codes (and optionally poses) a fraction towards parts of another shape.

Latent interpolation as SPAGHETTI does it, per part: ``t = 0`` keeps the part, ``t = 1``
takes the reference part's code (and, with ``pose``, its Gaussian), values in between
blend them (:mod:`splice_core.interpolation`). The reference shape is named like a
``mix`` source, so the history stores it and a session replays exactly.
"""

from __future__ import annotations

from typing import Any

import attrs

from splice_core.errors import InvalidValueError, PartIndexError, UnknownLabelError
from splice_core.interpolation import check_fraction, interpolate_part
from splice_core.op import OpContext, Operation, parts_field
from splice_core.selection import normalize_selector, select_parts
from splice_core.shape import PartShape


def _optional_selector(value: Any) -> tuple | None:
    return None if value is None else normalize_selector(value)


def _fraction(value: Any) -> float:
    return check_fraction(value, "t")


def _flag(value: Any) -> bool:
    if not isinstance(value, bool):
        raise InvalidValueError(f"pose: expected true or false, got {value!r}")
    return value


@attrs.frozen
class InterpolateOp(Operation):
    """Move the selected parts a fraction ``t`` towards parts ``towards`` of shape ``source``.

    One reference part serves every selected part; otherwise the selected parts and the
    reference parts pair in index order and their counts must match. ``towards``
    defaults to the same selector as ``parts`` (``parts=leg`` goes towards the
    reference's legs).
    """

    name = "interpolate"
    summary = "move parts' codes (and optionally poses) a fraction t towards parts of another shape"

    source: str = attrs.field(
        converter=str, metadata={"help": "name of the reference shape to interpolate towards", "type": "str"}
    )
    parts: tuple = parts_field("parts of this shape to change: indices and/or labels, '*' for all")
    t: float = attrs.field(
        converter=_fraction, metadata={"help": "fraction in [0, 1]: 0 keeps the part, 1 takes the reference's code"}
    )
    towards: tuple | None = attrs.field(
        default=None,
        converter=_optional_selector,
        metadata={"help": "parts of the source: an index or a label (default: the same as parts)", "type": "parts"},
    )
    pose: bool = attrs.field(
        default=False, converter=_flag, metadata={"help": "also interpolate the pose (centre, radii, rotation)"}
    )

    def referenced_shapes(self) -> tuple[str, ...]:
        return (self.source,)

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        reference = ctx.shape(self.source)
        if reference.dim_z != shape.dim_z:
            raise InvalidValueError(
                f"interpolate: source {self.source!r} has latent size {reference.dim_z}, this shape {shape.dim_z}"
            )
        slots = select_parts(shape, self.parts)
        targets = self._reference_parts(reference)
        if len(targets) == 1:
            targets = targets * len(slots)
        if len(targets) != len(slots):
            raise InvalidValueError(
                f"interpolate: {len(slots)} parts to change but {len(targets)} reference parts in "
                f"{self.source!r}; select one reference part or as many as parts"
            )
        return shape.replace_parts(
            {
                slot: interpolate_part(shape.parts[slot], reference.parts[target], self.t, pose=self.pose)
                for slot, target in zip(slots, targets, strict=True)
            }
        )

    def _reference_parts(self, reference: PartShape) -> tuple[int, ...]:
        """Indices of the reference parts, with errors that say the selection was in the source."""
        try:
            return select_parts(reference, self.towards if self.towards is not None else self.parts)
        except UnknownLabelError as error:
            raise UnknownLabelError(f"interpolate: in source {self.source!r}: {error}") from error
        except PartIndexError as error:
            raise PartIndexError(f"interpolate: in source {self.source!r}: {error}") from error
