"""The one exception type the data layer raises for bad input files or arrays."""

from __future__ import annotations


class ShapeDataError(ValueError):
    """A shape file or array is missing, unreadable or inconsistent.

    The message always names the offending file (when there is one) and what was wrong,
    e.g. ``"chair_12.obj: face index 31 out of range (30 vertices)"``.
    """


def where(path: object) -> str:
    """Prefix for error messages: ``"<path>: "`` or ``""`` when there is no path."""
    return f"{path}: " if path not in (None, "") else ""
