"""``mix``: bring parts in from another shape, optionally in place of parts of this one."""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.gaussian import Gaussian
from splice_core.op import OpContext, Operation
from splice_core.selection import normalize_selector, select_parts
from splice_core.shape import PartShape
from splice_ops.scale import scale_gaussian_world

FIT_NONE = "none"
FIT_CENTER = "center"
FIT_BOX = "box"
FIT_AUTO = "auto"
_FITS = (FIT_AUTO, FIT_NONE, FIT_CENTER, FIT_BOX)


def _optional_selector(value: Any) -> tuple | None:
    if value is None or (isinstance(value, list | tuple) and len(value) == 0):
        return None
    return normalize_selector(value)


def _fit(value: Any) -> str:
    if value not in _FITS:
        raise InvalidValueError(f"fit: expected one of {list(_FITS)}, got {value!r}")
    return value


def _world_extent(g: Gaussian) -> np.ndarray:
    """(3,) standard deviation of the Gaussian along each world axis."""
    return np.sqrt(np.diag(g.covariance))


def fit_pose(incoming: Gaussian, target: Gaussian, fit: str) -> Gaussian:
    """Place ``incoming`` where ``target`` is.

    ``center`` moves it onto the target's centre; ``box`` also scales it along world axes
    so its extent matches the target's (its own orientation is kept, since a part's
    code describes its geometry in world orientation).
    """
    if fit == FIT_NONE:
        return incoming
    moved = incoming.translated(target.center - incoming.center)
    if fit == FIT_CENTER:
        return moved
    return scale_gaussian_world(moved, _world_extent(target) / _world_extent(incoming), target.center)


@attrs.frozen
class MixOp(Operation):
    """Take parts ``take`` of reference shape ``source``.

    Without ``replace`` the parts are appended. With ``replace`` they take the slots of
    the replaced parts (sorted order pairs with sorted order; one taken part may fill
    several slots). ``fit`` places each incoming part onto the part it replaces:
    ``none``, ``center``, ``box`` (centre + world extent), ``auto`` (``box`` when
    replacing, otherwise ``none``).
    """

    name = "mix"
    summary = "take parts from another shape, optionally replacing parts of this one"

    source: str = attrs.field(
        converter=str, metadata={"help": "name of the reference shape to take parts from", "type": "str"}
    )
    take: tuple = attrs.field(
        converter=normalize_selector, metadata={"help": "parts of the source: indices and/or labels", "type": "parts"}
    )
    replace: tuple | None = attrs.field(
        default=None,
        converter=_optional_selector,
        metadata={"help": "parts of this shape to replace (default: append)", "type": "parts"},
    )
    fit: str = attrs.field(default=FIT_AUTO, converter=_fit, metadata={"help": "none | center | box | auto"})

    def __attrs_post_init__(self) -> None:
        if self.replace is None and self.fit in (FIT_CENTER, FIT_BOX):
            raise InvalidValueError(f"mix: fit={self.fit!r} needs parts to replace")

    def referenced_shapes(self) -> tuple[str, ...]:
        return (self.source,)

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        donor = ctx.shape(self.source)
        if donor.dim_z != shape.dim_z:
            raise InvalidValueError(
                f"mix: source {self.source!r} has latent size {donor.dim_z}, this shape {shape.dim_z}"
            )
        taken = [
            attrs.evolve(donor.parts[i], source=donor.parts[i].source or donor.metadata.get("name", self.source))
            for i in select_parts(donor, self.take)
        ]
        if self.replace is None:
            return shape.append_parts(taken)
        slots = select_parts(shape, self.replace)
        if len(taken) == 1:
            taken = taken * len(slots)
        if len(taken) != len(slots):
            raise InvalidValueError(
                f"mix: took {len(taken)} parts but {len(slots)} to replace; give equal counts or take one part"
            )
        fit = FIT_BOX if self.fit == FIT_AUTO else self.fit
        return shape.replace_parts(
            {
                slot: part.with_pose(fit_pose(part.g, shape.parts[slot].g, fit))
                for slot, part in zip(slots, taken, strict=True)
            }
        )
