"""One part of a shape: a latent geometry code, a Gaussian pose and a validity flag."""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.gaussian import Gaussian


def _latent(value: Any) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float32)
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"Part.z: cannot convert {type(value).__name__} to float32") from error
    if array.ndim != 1 or array.size == 0:
        raise InvalidValueError(f"Part.z: expected a non-empty 1-D latent code, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidValueError("Part.z: contains NaN or infinite values")
    array.setflags(write=False)
    return array


def _gaussian(value: Any) -> Gaussian:
    if not isinstance(value, Gaussian):
        raise InvalidValueError(f"Part.g: expected a Gaussian, got {type(value).__name__}")
    return value


def _optional_str(value: Any) -> str | None:
    return None if value is None else str(value)


@attrs.frozen
class Part:
    """An immutable part.

    Attributes:
        z: (dim_z,) float32 latent geometry code.
        g: pose, see :class:`~splice_core.gaussian.Gaussian`.
        valid: False once the part is deleted; invalid parts are kept (so indices stay
            stable and undo is cheap) but never decoded. See ``PartShape.compact``.
        label: semantic label such as ``"leg"``, or None.
        source: id of the shape the part came from (e.g. after a ``mix``), or None.
        name: the part's name as the imported file wrote it (``"Leg.001"``, ``"leg_4"``)
            when ``label`` was normalised from it, or None. Informational: selection
            goes by ``label``.
    """

    z: np.ndarray = attrs.field(converter=_latent, eq=attrs.cmp_using(eq=np.array_equal))
    g: Gaussian = attrs.field(converter=_gaussian)
    valid: bool = attrs.field(default=True, converter=bool)
    label: str | None = attrs.field(default=None, converter=_optional_str)
    source: str | None = attrs.field(default=None, converter=_optional_str)
    name: str | None = attrs.field(default=None, converter=_optional_str)

    def with_pose(self, g: Gaussian) -> Part:
        """The same part at a new pose."""
        return attrs.evolve(self, g=g)
