"""A file holding many shapes (the encoded training set): format ``splice-shape-set``.

The container is the project's ``.npz`` + JSON header (:mod:`splice_core.file_format`).
All parts of all shapes are concatenated: ``z`` (N_parts, dim_z) float32, ``g``
(N_parts, 15) float64, ``valid`` (N_parts,) bool, and ``counts`` (N_shapes,) int64 parts
per shape; labels, sources and metadata are in the header, one entry per shape.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from splice_core.errors import InvalidValueError, ShapeFileError
from splice_core.file_format import read_container, shape_from_record, shape_to_record, write_container
from splice_core.shape import PartShape

SHAPE_SET_FORMAT = "splice-shape-set"


def save_shape_set(shapes: Sequence[PartShape], path: str | os.PathLike[str]) -> Path:
    """Atomically write ``shapes`` (all with the same latent size) to one file."""
    if not shapes:
        raise InvalidValueError("save_shape_set: no shapes given")
    records = [shape_to_record(shape, "") for shape in shapes]
    dims = {arrays["z"].shape[1] for arrays, _ in records}
    if len(dims) != 1:
        raise InvalidValueError(f"save_shape_set: shapes have different latent sizes {sorted(dims)}")
    arrays = {name: np.concatenate([rec[name] for rec, _ in records]) for name in ("z", "g", "valid")}
    arrays["counts"] = np.array([len(shape) for shape in shapes], dtype=np.int64)
    return write_container(path, {"format": SHAPE_SET_FORMAT, "shapes": [meta for _, meta in records]}, arrays)


def load_shape_set(path: str | os.PathLike[str]) -> list[PartShape]:
    """Read a file written by :func:`save_shape_set` (no pickles)."""
    header, arrays = read_container(path, SHAPE_SET_FORMAT)
    try:
        counts = arrays["counts"]
        metas = header["shapes"]
        if len(counts) != len(metas) or counts.sum() != len(arrays["z"]):
            raise InvalidValueError("part counts do not match the arrays")
        starts = np.concatenate([[0], np.cumsum(counts)])
        return [
            shape_from_record({k: arrays[k][starts[i] : starts[i + 1]] for k in ("z", "g", "valid")}, metas[i], "")
            for i in range(len(counts))
        ]
    except (KeyError, TypeError, IndexError, ValueError) as error:
        raise ShapeFileError(f"{path}: malformed shape set ({error})") from error
