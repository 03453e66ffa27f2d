"""The on-disk container shared by shape and session files.

A file is an uncompressed ``.npz`` (a zip of ``.npy`` arrays) read with
``allow_pickle=False``. The array ``header`` holds one UTF-8 JSON document::

    {"format": "splice-shape" | "splice-session", "version": 1, ...}

Every other array is numeric or boolean. Shapes are stored under a prefix as
``<prefix>z`` (P, dim_z) float32, ``<prefix>g`` (P, 15) float64 packed Gaussians and
``<prefix>valid`` (P,) bool, with labels, sources, names and metadata in the header.
Files written before parts had names carry no ``names`` list; they read as all None.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from splice_core.atomic import write_atomic
from splice_core.errors import FileVersionError, InvalidValueError, ShapeFileError
from splice_core.gaussian import Gaussian
from splice_core.part import Part
from splice_core.shape import MAX_PARTS, PartShape

FORMAT_VERSION = 1


def shape_to_record(shape: PartShape, prefix: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Split a shape into arrays (keyed under ``prefix``) and JSON-able metadata."""
    n = len(shape)
    dim_z = shape.dim_z or 0
    arrays = {
        f"{prefix}z": np.array([p.z for p in shape.parts], dtype=np.float32).reshape(n, dim_z),
        f"{prefix}g": np.array([p.g.pack() for p in shape.parts], dtype=np.float64).reshape(n, 15),
        f"{prefix}valid": np.array([p.valid for p in shape.parts], dtype=bool).reshape(n),
    }
    meta = {
        "labels": [p.label for p in shape.parts],
        "sources": [p.source for p in shape.parts],
        "names": [p.name for p in shape.parts],
        "metadata": dict(shape.metadata),
    }
    return arrays, meta


def shape_from_record(arrays: dict[str, np.ndarray], meta: dict[str, Any], prefix: str) -> PartShape:
    """Inverse of :func:`shape_to_record`; raises ``KeyError``/``InvalidValueError`` on bad data."""
    z, g, valid = arrays[f"{prefix}z"], arrays[f"{prefix}g"], arrays[f"{prefix}valid"]
    labels, sources = meta["labels"], meta["sources"]
    n = len(z)
    if n > MAX_PARTS:  # refuse before building any part
        raise InvalidValueError(f"shape record {prefix!r}: {n} parts, more than the {MAX_PARTS} a shape may hold")
    names = meta.get("names")
    if names is None:  # written before parts had names
        names = [None] * n
    if not (len(g) == len(valid) == len(labels) == len(sources) == len(names) == n) or g.shape[1:] != (15,):
        raise InvalidValueError(f"shape record {prefix!r}: inconsistent part counts or layout")
    parts = [
        Part(
            z=z[i],
            g=Gaussian.from_packed(g[i]),
            valid=bool(valid[i]),
            label=labels[i],
            source=sources[i],
            name=names[i],
        )
        for i in range(n)
    ]
    return PartShape(parts=parts, metadata=meta.get("metadata") or {})


#: Most memory the arrays of one shape or session file may claim (checked from their
#: headers before loading): 1024 parts × 4096-number codes × 4 bytes is 16 MB per shape,
#: so this leaves room for long histories while a forged header cannot exhaust memory.
MAX_ARRAY_BYTES = 512 * 2**20


def write_container(path: str | os.PathLike[str], header: dict[str, Any], arrays: dict[str, np.ndarray]) -> Path:
    """Atomically write ``header`` + ``arrays`` as an ``.npz`` file."""
    payload = {"header": np.array(json.dumps({**header, "version": FORMAT_VERSION}))}
    payload.update(arrays)
    buffer = io.BytesIO()
    np.savez(buffer, **payload)
    return write_atomic(path, lambda file: file.write(buffer.getvalue()))


def _check_members(path: Path) -> None:
    """Read every array's ``.npy`` header and refuse the file before anything is allocated
    when an array is not plain numbers (object, complex, structured) or the arrays would
    take more than :data:`MAX_ARRAY_BYTES` in memory."""
    total = 0
    with zipfile.ZipFile(path) as archive:
        for member in archive.infolist():
            with archive.open(member) as stream:
                version = np.lib.format.read_magic(stream)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
                else:
                    shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
            if dtype.hasobject or dtype.kind not in "biufU" or dtype.names is not None:
                raise ShapeFileError(f"{path}: array {member.filename!r} has dtype {dtype}, not plain numbers")
            total += int(np.prod(shape, dtype=object)) * dtype.itemsize
            if total > MAX_ARRAY_BYTES:
                raise ShapeFileError(
                    f"{path}: its arrays would take more than {MAX_ARRAY_BYTES // 2**20} MB in memory "
                    f"({member.filename!r} claims shape {shape}); refusing to load it"
                )


def _read_raw(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    if not path.is_file():
        raise ShapeFileError(f"{path}: no such file")
    try:
        _check_members(path)
        with np.load(path, allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except ShapeFileError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, MemoryError) as error:
        raise ShapeFileError(f"{path}: not a readable SPLICE file ({type(error).__name__}: {error})") from error
    if "header" not in arrays:
        raise ShapeFileError(f"{path}: no header; not a SPLICE file")
    try:
        header = json.loads(str(arrays.pop("header")))
    except (json.JSONDecodeError, RecursionError) as error:
        raise ShapeFileError(f"{path}: header is not valid JSON ({type(error).__name__})") from error
    if not isinstance(header, dict):
        raise ShapeFileError(f"{path}: header is not a JSON object")
    return header, arrays


def peek_format(path: str | os.PathLike[str]) -> str | None:
    """The ``format`` name a SPLICE file declares (``splice-shape``, ``splice-session``)."""
    return _read_raw(Path(path))[0].get("format")


def read_container(path: str | os.PathLike[str], expected_format: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read a container, checking its format name and version.

    Raises:
        ShapeFileError: missing, unreadable, truncated or foreign file.
        FileVersionError: a version this code cannot read.
    """
    path = Path(path)
    header, arrays = _read_raw(path)
    if header.get("format") != expected_format:
        raise ShapeFileError(f"{path}: expected a {expected_format!r} file, found format {header.get('format')!r}")
    version = header.get("version")
    if version != FORMAT_VERSION:
        raise FileVersionError(
            f"{path}: file format version {version!r} is not supported (this SPLICE reads version {FORMAT_VERSION})"
        )
    return header, arrays


def save_shape(shape: PartShape, path: str | os.PathLike[str]) -> Path:
    """Write one shape (format ``splice-shape``) atomically."""
    arrays, meta = shape_to_record(shape, "")
    return write_container(path, {"format": "splice-shape", "shape": meta}, arrays)


def load_shape(path: str | os.PathLike[str]) -> PartShape:
    """Read a file written by :func:`save_shape`.

    Raises:
        ShapeFileError, FileVersionError: see :func:`read_container`; also for arrays
            that fail validation (NaN, non-orthonormal rotation, ...), naming the file.
    """
    header, arrays = read_container(path, "splice-shape")
    try:
        return shape_from_record(arrays, header["shape"], "")
    except (KeyError, TypeError, IndexError, InvalidValueError, OverflowError, RecursionError, ValueError) as error:
        raise ShapeFileError(f"{path}: malformed shape data ({error})") from error
