"""Where the editor finds shapes to mix parts from: bundled samples or shape/session files."""

from __future__ import annotations

import os
from collections.abc import Container
from pathlib import Path

from splice_core.errors import InvalidValueError
from splice_core.file_format import load_shape, peek_format
from splice_core.samples import BUNDLED, sample_shape
from splice_core.session_file import SESSION_FORMAT, load_session
from splice_core.shape import PartShape

#: Prefix that names a bundled sample instead of a file (``sample:chair``).
SAMPLE_PREFIX = "sample:"


def read_shape_file(path: str | os.PathLike[str]) -> PartShape:
    """The shape in a shape file, or the current shape of a session file."""
    if peek_format(path) == SESSION_FORMAT:
        history, _ = load_session(path)
        return history.current
    return load_shape(path)


def source_name(spec: str) -> str:
    """A short name for a source: the sample's name, or the file name without ``.shape.npz`` etc."""
    if spec.startswith(SAMPLE_PREFIX):
        return spec[len(SAMPLE_PREFIX) :]
    name = Path(spec).name
    for suffix in (".npz", ".shape", ".session"):
        name = name.removesuffix(suffix)
    return name or "source"


def unique_name(name: str, taken: Container[str]) -> str:
    """``name``, or ``name-2``, ``name-3``, ... whichever is not in ``taken``."""
    candidate, k = name, 2
    while candidate in taken:
        candidate, k = f"{name}-{k}", k + 1
    return candidate


def load_source(spec: str) -> tuple[str, PartShape]:
    """Resolve a source: ``sample:NAME`` or a bare bundled name, else a shape or session file path.

    Returns:
        (suggested name, shape).
    Raises:
        InvalidValueError: empty spec or unknown sample; ShapeFileError/OSError from reading a file.
    """
    spec = spec.strip()
    if not spec:
        raise InvalidValueError("source: give a bundled sample (e.g. 'sample:chair') or a shape/session file path")
    sample = spec[len(SAMPLE_PREFIX) :] if spec.startswith(SAMPLE_PREFIX) else spec
    if spec.startswith(SAMPLE_PREFIX) or (sample in BUNDLED and not Path(spec).exists()):
        return f"sample-{sample}", sample_shape(sample)
    if not Path(spec).is_file():
        raise InvalidValueError(
            f"source {spec!r}: no such file, and not a bundled sample ({', '.join(SAMPLE_PREFIX + b for b in BUNDLED)})"
        )
    return source_name(spec), read_shape_file(spec)
