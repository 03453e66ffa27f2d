"""Choosing parts by index or by label: the one helper every op uses."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from splice_core.errors import InvalidValueError, PartIndexError, UnknownLabelError
from splice_core.shape import PartShape

#: Selects every valid part.
ALL_PARTS = "*"

Selector = int | str


def normalize_selector(value: Any) -> tuple[Selector, ...]:
    """Turn user input into a tuple of selectors, validating types.

    Accepts one index, one label, or a sequence mixing both (``[0, "leg"]``). A string
    of digits (as typed on a command line) is an index.

    Raises:
        InvalidValueError: for an empty selection or an entry of the wrong type.
    """
    items = [value] if isinstance(value, int | str) else list(value) if isinstance(value, Iterable) else None
    if items is None:
        raise InvalidValueError(f"parts: expected an index, a label or a list of them, got {value!r}")
    selectors: list[Selector] = []
    for item in items:
        if isinstance(item, bool):
            raise InvalidValueError(f"parts: {item!r} is not a part index or label")
        if isinstance(item, int) or isinstance(item, float) and item.is_integer():
            selectors.append(int(item))
        elif isinstance(item, str) and item.strip():
            text = item.strip()
            selectors.append(int(text) if text.lstrip("-").isdigit() else text)
        else:
            raise InvalidValueError(f"parts: {item!r} is not a part index or label")
    if not selectors:
        raise InvalidValueError("parts: the selection is empty")
    return tuple(selectors)


def select_parts(shape: PartShape, selectors: Iterable[Selector], allow_invalid: bool = False) -> tuple[int, ...]:
    """Resolve selectors to sorted, unique, non-negative part indices.

    Args:
        shape: the shape to select from.
        selectors: indices (negative counts from the end), labels, or :data:`ALL_PARTS`.
        allow_invalid: whether deleted parts may be selected by index.
    Raises:
        PartIndexError: an index is out of range, or names a deleted part.
        UnknownLabelError: a label matches no valid part.
    """
    chosen: set[int] = set()
    for selector in selectors:
        if isinstance(selector, str):
            if selector == ALL_PARTS:
                matches = set(shape.valid_indices)
            else:
                matches = {i for i in shape.valid_indices if shape.parts[i].label == selector}
            if not matches:
                known = sorted({label for label in shape.labels if label is not None})
                raise UnknownLabelError(
                    f"no valid part is labelled {selector!r}; labels in this shape: {known or 'none'}"
                )
            chosen |= matches
        else:
            index = shape.check_index(selector)
            if not allow_invalid and not shape.parts[index].valid:
                raise PartIndexError(f"part {index} is deleted; undo the delete or pick another part")
            chosen.add(index)
    return tuple(sorted(chosen))
