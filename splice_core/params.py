"""Parsing ``-p name=value`` options into op parameters."""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

from splice_core.errors import InvalidValueError


def parse_value(text: str) -> Any:
    """JSON when it parses (``0.1``, ``[0, 0.1, 0]``, ``true``, ``null``), else a
    comma-separated list of such values (``0,0.1,0``, ``leg,3``), else the string."""
    text = text.strip()
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        pass
    if "," in text:
        return [parse_value(item) for item in text.split(",") if item.strip()]
    return text


def parse_params(pairs: Iterable[str]) -> dict[str, Any]:
    """``["offset=0,0.1,0", "parts=leg"]`` -> ``{"offset": [0, 0.1, 0], "parts": "leg"}``."""
    params: dict[str, Any] = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name.strip():
            raise InvalidValueError(f"parameter {pair!r}: expected NAME=VALUE")
        if name.strip() in params:
            raise InvalidValueError(f"parameter {name.strip()!r} given twice")
        params[name.strip()] = parse_value(value)
    return params
