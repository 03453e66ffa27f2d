"""SPLICE: part-level editing of 3D shapes with a neural implicit representation.

The public API::

    from splice_core import Editor, PartShape, Part, Gaussian, sample_shape

    editor = Editor(sample_shape("chair"))
    editor.apply("move", parts="leg", offset=(0, -0.05, 0))
    editor.undo()
    editor.save("chair.session.npz")
"""

from splice_core.editor import Editor
from splice_core.errors import (
    FileVersionError,
    HistoryError,
    InvalidValueError,
    MissingDependencyError,
    MissingServiceError,
    OpVetoedError,
    PartIndexError,
    PluginError,
    ShapeFileError,
    SpliceError,
    UnknownBackendError,
    UnknownLabelError,
    UnknownOpError,
)
from splice_core.file_format import load_shape, save_shape
from splice_core.gaussian import Gaussian
from splice_core.history import History, HistoryEntry
from splice_core.op import OpContext, Operation
from splice_core.part import Part
from splice_core.plugins import PluginRegistry, hookimpl
from splice_core.samples import sample_shape
from splice_core.selection import select_parts
from splice_core.session_file import load_session, save_session
from splice_core.shape import PartShape, batch_shapes

__version__ = "0.1.0"

__all__ = [
    "Editor",
    "FileVersionError",
    "Gaussian",
    "History",
    "HistoryEntry",
    "HistoryError",
    "InvalidValueError",
    "MissingDependencyError",
    "MissingServiceError",
    "OpContext",
    "OpVetoedError",
    "Operation",
    "Part",
    "PartIndexError",
    "PartShape",
    "PluginError",
    "PluginRegistry",
    "ShapeFileError",
    "SpliceError",
    "UnknownBackendError",
    "UnknownLabelError",
    "UnknownOpError",
    "batch_shapes",
    "hookimpl",
    "load_session",
    "load_shape",
    "sample_shape",
    "save_session",
    "save_shape",
    "select_parts",
]
