"""Reading a request's JSON body and its fields, with a :class:`BadRequest` naming the field.

JSON gives ``float`` for ``1e300`` and, with Python's defaults, accepts ``NaN`` and
``Infinity``; these readers refuse the non-standard constants and check every type, so a
wrong type is a 400 with a message instead of a ``TypeError`` deep inside an op.
"""

from __future__ import annotations

import json
import math
from typing import Any

from splice_apps.server.errors import BadRequest


def _refuse_constant(name: str) -> Any:
    raise BadRequest(f"request body is not standard JSON: {name} is not a number")


def json_object(body: bytes) -> dict[str, Any]:
    """The request body as a JSON object (an empty body is ``{}``)."""
    if not body.strip():
        return {}
    try:
        data = json.loads(body, parse_constant=_refuse_constant)
    except ValueError as error:  # also UnicodeDecodeError, and integers of over 4300 digits
        raise BadRequest(f"request body is not JSON: {error}") from error
    except RecursionError as error:  # thousands of nested brackets
        raise BadRequest("request body is nested too deeply") from error
    if not isinstance(data, dict):
        raise BadRequest("request body must be a JSON object")
    return data


def _kind_name(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(k.__name__ for k in kinds)


def field(body: dict[str, Any], name: str, kind: type | tuple[type, ...]) -> Any:
    """Field ``name``, which must be there and be of type ``kind`` (an integral float counts as an int)."""
    if name not in body:
        raise BadRequest(f"missing field {name!r}")
    value = body[name]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if int in kinds and isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        raise BadRequest(f"field {name!r} must be {_kind_name(kind)}, got {type(value).__name__}")
    return value


def optional(body: dict[str, Any], name: str, kind: type | tuple[type, ...], default: Any = None) -> Any:
    """Field ``name`` when it is there and not null, else ``default``."""
    if body.get(name) is None:
        return default
    return field(body, name, kind)


def index(body: dict[str, Any], name: str) -> int:
    """Field ``name`` as a non-negative integer index (negative indices are a command-line convenience only)."""
    value = field(body, name, int)
    if value < 0:
        raise BadRequest(f"field {name!r} must be an index >= 0, got {value}")
    return value


def optional_text(body: dict[str, Any], name: str) -> str | None:
    """Field ``name`` as stripped text; None when missing, null or blank."""
    value = optional(body, name, str)
    if value is None or not value.strip():
        return None
    return value.strip()


def numbers(body: dict[str, Any], name: str, size: int) -> tuple[float, ...]:
    """Field ``name`` as a list of ``size`` finite numbers."""
    value = field(body, name, list)
    if len(value) != size or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise BadRequest(f"field {name!r} must be a list of {size} numbers, got {value!r}"[:300])
    try:
        result = tuple(float(v) for v in value)
    except OverflowError as error:  # an integer beyond float range
        raise BadRequest(f"field {name!r} must be finite numbers, got {value!r}"[:300]) from error
    if not all(math.isfinite(v) for v in result):
        raise BadRequest(f"field {name!r} must be finite numbers, got {value!r}"[:300])
    return result


def part_selector(body: dict[str, Any], name: str) -> Any:
    """Field ``name`` as the ops take parts: an index, a label, ``*``, or a list of those."""
    value = field(body, name, (int, str, list))
    items = value if isinstance(value, list) else [value]
    if not all(isinstance(v, int | str) and not isinstance(v, bool) for v in items):
        raise BadRequest(f"field {name!r} must be part indices or labels, got {value!r}"[:300])
    return value
