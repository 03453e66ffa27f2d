"""The data layer's error type (defined in the core's one hierarchy) and its message prefix."""

from __future__ import annotations

from splice_core.errors import ShapeDataError

__all__ = ["ShapeDataError", "where"]


def where(path: object) -> str:
    """Prefix for error messages: ``"<path>: "`` or ``""`` when there is no path."""
    return f"{path}: " if path not in (None, "") else ""
