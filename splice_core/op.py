"""What an edit operation is, and the context it runs in.

An operation is a frozen ``attrs`` class deriving from :class:`Operation`:

* ``name`` (class variable) is how users and history files refer to it;
* its attrs fields are its parameters, plain data (numbers, strings, tuples), validated
  by converters and validators so that a bad value fails in the constructor;
* ``apply(shape, ctx)`` returns a new :class:`PartShape` and is pure: the same shape,
  parameters and ``ctx.seed`` always give the same result.

Document each parameter with ``attrs.field(metadata={"help": "..."})``; ``splice ops``
prints it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import attrs
import numpy as np

from splice_core.errors import InvalidValueError, UnknownOpError
from splice_core.known_fields import check_known_fields, field_names
from splice_core.selection import normalize_selector
from splice_core.shape import PartShape


@attrs.frozen
class OpContext:
    """Everything an op may use besides the shape itself.

    Attributes:
        seed: seed for any randomness (``numpy.random.default_rng(seed)``).
        shapes: other shapes by name, e.g. the donor of a ``mix``.
        services: optional services by name (a decoder backend, a diffusion model);
            ops that need one raise a clear error when it is absent.
    """

    seed: int = 0
    shapes: Mapping[str, PartShape] = attrs.field(factory=dict)
    services: Mapping[str, Any] = attrs.field(factory=dict)

    def shape(self, name: str) -> PartShape:
        try:
            return self.shapes[name]
        except KeyError:
            raise InvalidValueError(
                f"no reference shape named {name!r}; available: {sorted(self.shapes) or 'none'}"
            ) from None

    def rng(self) -> np.random.Generator:
        return np.random.default_rng(self.seed)


class Operation:
    """Base class of edit operations (see the module docstring)."""

    name: ClassVar[str] = ""
    #: One line shown by ``splice ops``.
    summary: ClassVar[str] = ""
    #: Names of ``ctx.services`` entries the op needs (e.g. ``("diffusion",)``); hosts
    #: such as the CLI use this to load them only when such an op runs.
    services: ClassVar[tuple[str, ...]] = ()

    def apply(self, shape: PartShape, ctx: OpContext) -> PartShape:
        raise NotImplementedError

    def referenced_shapes(self) -> tuple[str, ...]:
        """Names of ``ctx.shapes`` entries this op reads (stored with its history entry)."""
        return ()

    def params(self) -> dict[str, Any]:
        """Parameters as JSON-able plain data; ``type(op).from_params(op.params()) == op``."""
        return {field.name: _plain(getattr(self, field.name)) for field in attrs.fields(type(self))}

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> Operation:
        """Build from plain data, rejecting unknown parameter names."""
        check_known_fields(params, field_names(cls), f"parameter(s) of op {cls.name!r}")
        try:
            return cls(**params)
        except TypeError as error:  # a required parameter is missing
            raise InvalidValueError(f"op {cls.name!r}: {error}") from error

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One entry per parameter: name, type, default (or required), help."""
        rows = []
        for field in attrs.fields(cls):
            default = field.default
            has_default = default is not attrs.NOTHING
            if isinstance(default, attrs.Factory):  # type: ignore[arg-type]
                default = default.factory()
            rows.append(
                {
                    "name": field.name,
                    "type": field.metadata.get("type", getattr(field.type, "__name__", str(field.type))),
                    "required": not has_default,
                    "default": _plain(default) if has_default else None,
                    "help": field.metadata.get("help", ""),
                }
            )
        return rows


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [_plain(item) for item in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


# --- parameter converters shared by the built-in ops ---------------------------------


#: Largest magnitude an offset or a point may have. Shapes live in [-0.5, 0.5]³; beyond
#: this a value is a typo, and float32 codes and poses would lose precision silently.
MAX_COORDINATE = 100.0


def vector3(name: str) -> Any:
    """Converter: three finite floats as a tuple, each within ±:data:`MAX_COORDINATE`."""

    def convert(value: Any) -> tuple[float, float, float]:
        try:
            array = np.asarray(value, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as error:
            raise InvalidValueError(f"{name}: expected 3 numbers, got {value!r}") from error
        if array.shape != (3,):
            raise InvalidValueError(f"{name}: expected 3 numbers, got {value!r}")
        if not np.all(np.isfinite(array)):
            raise InvalidValueError(f"{name}: must be finite, got {array.tolist()}")
        if np.any(np.abs(array) > MAX_COORDINATE):
            raise InvalidValueError(f"{name}: each number must lie within ±{MAX_COORDINATE:g}, got {array.tolist()}")
        return tuple(float(v) for v in array)  # type: ignore[return-value]

    return convert


def finite_float(name: str) -> Any:
    """Converter: one finite float."""

    def convert(value: Any) -> float:
        try:
            number = float(value)
        except (TypeError, ValueError) as error:
            raise InvalidValueError(f"{name}: expected a number, got {value!r}") from error
        if not math.isfinite(number):
            raise InvalidValueError(f"{name}: must be finite, got {number}")
        return number

    return convert


def parts_field(help_text: str = "parts to edit: indices and/or labels ('leg'), '*' for all") -> Any:
    """The ``parts`` parameter every op that edits parts has."""
    return attrs.field(converter=normalize_selector, metadata={"help": help_text, "type": "parts"})


def lookup_op(ops: Mapping[str, type[Operation]], name: str) -> type[Operation]:
    """``ops[name]`` or :class:`UnknownOpError` listing the known names."""
    try:
        return ops[name]
    except KeyError:
        raise UnknownOpError(f"unknown op {name!r}; registered ops: {', '.join(sorted(ops)) or 'none'}") from None
