"""The one check that plain data (a JSON config, op parameters) names only known fields."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import attrs

from splice_core.errors import InvalidValueError


def field_names(cls: type) -> set[str]:
    """The init-able field names of an attrs class."""
    return {f.name for f in attrs.fields(cls) if f.init}


def check_known_fields(data: Mapping[str, Any], known: Iterable[str], what: str) -> None:
    """Raise :class:`InvalidValueError` naming every key of ``data`` not in ``known``.

    Args:
        what: how the message names the target, e.g. ``"TrainConfig fields"``.
    """
    known = set(known)
    unknown = sorted(set(data) - known)
    if unknown:
        raise InvalidValueError(f"unknown {what}: {unknown}; known: {sorted(known)}")


def from_known_fields(cls: type, data: Mapping[str, Any]) -> Any:
    """``cls(**data)`` for an attrs class after :func:`check_known_fields`."""
    check_known_fields(data, field_names(cls), f"{cls.__name__} fields")
    return cls(**data)
