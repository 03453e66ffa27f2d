"""The editor's interpolation slider: which reference part it goes towards, and when a release
replaces the slider's previous edit instead of stacking on it.

A slider position means "``t`` of the way from where the part was when the slider was
first moved", so the history holds one ``interpolate`` entry per slider session: a
release while the last applied edit is this slider's own (same part, source, reference
part and pose) replaces that entry; any other edit, undo or change of part starts a new
session (the page resets the slider then).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from splice_core.errors import InvalidValueError
from splice_core.history import History
from splice_core.interpolation import match_parts_by_label
from splice_core.shape import PartShape
from splice_ops.interpolate import InterpolateOp


def reference_part(shape: PartShape, part: int, reference: PartShape, source: str) -> int:
    """The part of ``reference`` that part ``part`` of ``shape`` goes towards, by label.

    The ``k``-th valid part of a label pairs with the ``k``-th of that label in the
    reference (:func:`~splice_core.interpolation.match_parts_by_label`, what whole-shape
    interpolation uses); a part beyond the reference's count of its label takes the
    first of them.

    Raises:
        InvalidValueError: the reference has no valid part of that label.
    """
    partner = dict(match_parts_by_label(shape, reference).pairs).get(part)
    if partner is not None:
        return partner
    label = shape[part].label
    same = [j for j in reference.valid_indices if reference[j].label == label]
    if not same:
        raise InvalidValueError(
            f"interpolate: source {source!r} has no part labelled {label!r}; choose its part in 'towards'"
        )
    return same[0]


def slider_params(source: str, part: int, towards: int, t: float, pose: bool) -> dict[str, Any]:
    """The ``interpolate`` parameters of one slider release."""
    return {"source": source, "parts": [part], "t": t, "towards": [towards], "pose": pose}


def is_own_last_edit(history: History, params: Mapping[str, Any]) -> bool:
    """Whether the last applied edit is an ``interpolate`` with ``params`` apart from ``t``."""
    if history.cursor == 0:
        return False
    entry = history.entries[history.cursor - 1]
    if entry.op != InterpolateOp.name:
        return False
    ignore_t = {k: v for k, v in params.items() if k != "t"}
    return {k: v for k, v in dict(entry.params).items() if k != "t"} == ignore_t
