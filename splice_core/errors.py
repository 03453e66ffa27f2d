"""Every exception SPLICE raises on purpose.

All derive from :class:`SpliceError`, so a host application can catch one type. Each
also derives from the closest built-in (``ValueError``, ``IndexError``, ``LookupError``)
so generic handlers keep working. Messages name the offending field, file or value.
"""

from __future__ import annotations


class SpliceError(Exception):
    """Base class of all SPLICE errors."""


class InvalidValueError(SpliceError, ValueError):
    """A value is malformed: wrong shape or dtype, NaN/inf, non-orthonormal rotation,
    non-positive scale, bad parameter type."""


class PartIndexError(SpliceError, IndexError):
    """A part index is out of range, or refers to a deleted (invalid) part."""


class UnknownLabelError(SpliceError, LookupError):
    """A part label selects no part of the shape."""

    def __str__(self) -> str:  # LookupError would quote the message like a key
        return str(self.args[0]) if self.args else ""


class UnknownOpError(SpliceError, LookupError):
    """No registered operation has this name."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class UnknownBackendError(SpliceError, LookupError):
    """No registered decoder backend has this name."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class ShapeFileError(SpliceError, ValueError):
    """A shape or session file is missing, malformed, truncated or inconsistent."""


class FileVersionError(ShapeFileError):
    """A shape or session file was written in a format version this code cannot read."""


class ShapeDataError(SpliceError, ValueError):
    """An input mesh, data file or array is missing, unreadable or inconsistent.

    The message always names the offending file (when there is one) and what was wrong,
    e.g. ``"chair_12.obj: face index 31 out of range (30 vertices)"``.
    """


class PluginError(SpliceError):
    """A plugin is broken: duplicate op name, unknown hook, failing import."""


class OpVetoedError(SpliceError):
    """A plugin's ``splice_validate_op`` hook refused an edit."""


class HistoryError(SpliceError):
    """Undo with nothing to undo, redo with nothing to redo, or a replay mismatch."""


class MissingServiceError(SpliceError):
    """An op needs a service (such as the diffusion model) that the editor was not given."""


class MissingDependencyError(SpliceError, ImportError):
    """An optional feature needs a package that is not installed; the message says what to install."""
