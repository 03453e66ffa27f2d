"""The per-shape training record, its file format, and the functions that use it.

A :class:`TrainingRecord` holds everything training needs for one canonical-frame shape:
per-part encoder voxels and centroids, per-part occupancy grids over
:data:`OCCUPANCY_BOUNDS`, and labelled surface samples. It is built once by
:func:`build_record` (see :mod:`.record_build`), stored with :func:`save_record`
and read back with :func:`load_record`; :func:`occupancy_at` and
:func:`sample_training_points` (see :mod:`.record_query`) answer occupancy for any
per-part transforms.

File format (``.npz``, no pickle), version 1:

================  ===========================================================
key               content
================  ===========================================================
``meta``          0-d str, JSON: ``format``, ``version``, ``part_labels``,
                  ``category``, ``source``, ``occupancy_bounds``, array shapes
``part_voxels``   uint8 ``np.packbits`` of the flattened (P, R, R, R) bools
``occupancy``     uint8 ``np.packbits`` of the flattened (P, G, G, G) bools
``centroids``     (P, 3) float32
``surface_points`` (M, 3) float32
``surface_part``  (M,) int32
================  ===========================================================
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import attrs
import numpy as np

from splice_neural.data.cell_grid import OCCUPANCY_BOUNDS, voxel_size
from splice_neural.data.errors import ShapeDataError
from splice_neural.data.record_build import build_record
from splice_neural.data.record_query import occupancy_at, sample_training_points

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "OCCUPANCY_BOUNDS",
    "TrainingRecord",
    "build_record",
    "load_record",
    "occupancy_at",
    "sample_training_points",
    "save_record",
]

FORMAT_NAME = "splice.training_record"
FORMAT_VERSION = 1


def _bounds(value: object) -> np.ndarray:
    return np.asarray(value, dtype=np.float64)


@attrs.frozen(eq=False)
class TrainingRecord:
    """One shape, canonical frame (y up, front +z, inside [-0.5, 0.5]^3).

    Attributes:
        part_voxels: (P, R, R, R) bool encoder input; part p's grid covers the cube of
            side 1.0 centred on ``part_centroids[p]``, voxel edge 1/R.
        part_centroids: (P, 3) float32 centroid of each part's occupied volume.
        occupancy_grids: (P, G, G, G) bool per-part occupancy over ``occupancy_bounds``
            (voxel (i, j, k) centred at ``lo + (ijk + 0.5) * (hi - lo) / G``).
        surface_points: (M, 3) float32 area-weighted surface samples (>= 64 per part).
        surface_part: (M,) int64 part of each surface sample.
        part_labels: one label per part; category, source: metadata.
        occupancy_bounds: (2, 3) float64 box of the occupancy grids.
        distance_grids: optional (P, G, G, G) float16 signed distance of each part's
            surface at the occupancy grid's cell centres, negative inside, clamped to a
            band (:mod:`~.distance_grid`): sub-voxel training targets.
    """

    part_voxels: np.ndarray = attrs.field(converter=lambda v: np.asarray(v, dtype=bool))
    part_centroids: np.ndarray = attrs.field(converter=lambda v: np.asarray(v, np.float32))
    occupancy_grids: np.ndarray = attrs.field(converter=lambda v: np.asarray(v, dtype=bool))
    surface_points: np.ndarray = attrs.field(converter=lambda v: np.asarray(v, np.float32))
    surface_part: np.ndarray = attrs.field(converter=lambda v: np.asarray(v, np.int64))
    part_labels: tuple[str, ...] = attrs.field(converter=lambda v: tuple(str(s) for s in v))
    category: str = "unknown"
    source: str = ""
    occupancy_bounds: np.ndarray = attrs.field(factory=OCCUPANCY_BOUNDS.copy, converter=_bounds)
    distance_grids: np.ndarray | None = attrs.field(
        default=None, converter=lambda v: None if v is None else np.asarray(v, np.float16)
    )
    #: (P, 2, 3) float64 [min, max] corners of each part's occupied voxels (derived)
    part_boxes: np.ndarray = attrs.field(init=False, repr=False)
    #: (G, G, G) int16 owner of each voxel: part id, -1 empty, -2 several parts (derived)
    label_grid: np.ndarray = attrs.field(init=False, repr=False)

    def __attrs_post_init__(self) -> None:
        at = f"{self.source}: " if self.source else ""
        p = len(self.part_labels)
        if p == 0:
            raise ShapeDataError(f"{at}record has no parts")
        checks = [
            ("part_voxels", self.part_voxels, 4),
            ("occupancy_grids", self.occupancy_grids, 4),
        ]
        for name, array, ndim in checks:
            if array.ndim != ndim or array.shape[0] != p or len(set(array.shape[1:])) != 1:
                raise ShapeDataError(f"{at}{name} must be ({p}, R, R, R), got {array.shape}")
        if self.part_centroids.shape != (p, 3):
            raise ShapeDataError(f"{at}part_centroids must be ({p}, 3), got {self.part_centroids.shape}")
        m = len(self.surface_points)
        if self.surface_points.shape != (m, 3) or self.surface_part.shape != (m,):
            raise ShapeDataError(
                f"{at}surface_points (M, 3) and surface_part (M,) mismatch: "
                f"{self.surface_points.shape} vs {self.surface_part.shape}"
            )
        if m and (self.surface_part.min() < 0 or self.surface_part.max() >= p):
            raise ShapeDataError(f"{at}surface_part ids must lie in 0..{p - 1}")
        if np.any(np.diff(self.surface_part) < 0):
            raise ShapeDataError(f"{at}surface samples must be sorted by part (part-major)")
        for name, array in (("part_centroids", self.part_centroids), ("surface_points", self.surface_points)):
            if not np.all(np.isfinite(array)):
                raise ShapeDataError(f"{at}{name} contain non-finite values")
        if self.occupancy_bounds.shape != (2, 3) or not np.all(self.occupancy_bounds[1] > self.occupancy_bounds[0]):
            raise ShapeDataError(f"{at}occupancy_bounds must be (2, 3) with max > min")
        if self.distance_grids is not None and self.distance_grids.shape != self.occupancy_grids.shape:
            raise ShapeDataError(
                f"{at}distance_grids must be {self.occupancy_grids.shape}, got {self.distance_grids.shape}"
            )
        object.__setattr__(self, "part_boxes", _occupied_boxes(self.occupancy_grids, self.occupancy_bounds))
        object.__setattr__(self, "label_grid", _owner_grid(self.occupancy_grids))

    @property
    def distance_boxes(self) -> np.ndarray:
        """(P, 2, 3) part boxes grown by the distance band: where interpolated distances
        can be negative (a surface between cell centres can lie just outside the occupied cells)."""
        pad = voxel_size(self.occupancy_bounds, self.occupancy_resolution)
        return self.part_boxes + np.stack([-pad, pad])[None]

    @property
    def n_parts(self) -> int:
        return len(self.part_labels)

    @property
    def voxel_resolution(self) -> int:
        """R of ``part_voxels``."""
        return int(self.part_voxels.shape[1])

    @property
    def occupancy_resolution(self) -> int:
        """G of ``occupancy_grids``."""
        return int(self.occupancy_grids.shape[1])


def _occupied_boxes(grids: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """(P, 2, 3) world-space box of each part's occupied voxels (inverted if empty)."""
    p, g = grids.shape[0], grids.shape[1]
    pitch = (bounds[1] - bounds[0]) / g
    boxes = np.empty((p, 2, 3))
    boxes[:, 0], boxes[:, 1] = np.inf, -np.inf
    flat = grids.reshape(p, g, g * g)
    used_x = flat.any(axis=2)  # (P, G)
    used_yz = grids.any(axis=1)  # (P, G, G)
    for axis, used in enumerate((used_x, used_yz.any(axis=2), used_yz.any(axis=1))):
        has = used.any(axis=1)
        first = np.argmax(used, axis=1)
        last = g - 1 - np.argmax(used[:, ::-1], axis=1)
        boxes[has, 0, axis] = bounds[0, axis] + first[has] * pitch[axis]
        boxes[has, 1, axis] = bounds[0, axis] + (last[has] + 1) * pitch[axis]
    return boxes


def _owner_grid(grids: np.ndarray) -> np.ndarray:
    """(G, G, G) int16: the part occupying each voxel, -1 for none, -2 for several."""
    labels = np.full(grids.shape[1:], -1, dtype=np.int16)
    for part, grid in enumerate(grids):
        taken = grid & (labels != -1)
        labels[grid] = part
        labels[taken] = -2
    return labels


def save_record(record: TrainingRecord, path: str | Path) -> None:
    """Write ``record`` to ``path`` (``.npz``, format above); atomic (temp + rename)."""
    path = Path(path)
    meta = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "part_labels": list(record.part_labels),
        "category": record.category,
        "source": record.source,
        "occupancy_bounds": record.occupancy_bounds.tolist(),
        "part_voxels_shape": list(record.part_voxels.shape),
        "occupancy_shape": list(record.occupancy_grids.shape),
    }
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(
        tmp,
        meta=np.array(json.dumps(meta)),
        part_voxels=np.packbits(record.part_voxels.reshape(-1)),
        occupancy=np.packbits(record.occupancy_grids.reshape(-1)),
        centroids=record.part_centroids.astype(np.float32),
        surface_points=record.surface_points.astype(np.float32),
        surface_part=record.surface_part.astype(np.int32),
        **({} if record.distance_grids is None else {"distance": record.distance_grids.astype(np.float16)}),
    )
    os.replace(tmp, path)


def load_record(path: str | Path) -> TrainingRecord:
    """Read a record written by :func:`save_record` (never unpickles).

    Raises:
        ShapeDataError: missing/unreadable file, wrong format name or version, or
            inconsistent arrays.
    """
    path = Path(path)
    if not path.is_file():
        raise ShapeDataError(f"{path}: file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in data.files if k != "meta"}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ShapeDataError(f"{path}: unreadable record ({exc})") from exc
    if meta.get("format") != FORMAT_NAME:
        raise ShapeDataError(f"{path}: not a training record (format {meta.get('format')!r})")
    if meta.get("version") != FORMAT_VERSION:
        raise ShapeDataError(
            f"{path}: record format version {meta.get('version')} (this code reads "
            f"{FORMAT_VERSION}); rebuild the dataset"
        )
    try:
        vox_shape = tuple(meta["part_voxels_shape"])
        occ_shape = tuple(meta["occupancy_shape"])
        voxels = np.unpackbits(arrays["part_voxels"], count=int(np.prod(vox_shape)))
        occupancy = np.unpackbits(arrays["occupancy"], count=int(np.prod(occ_shape)))
        return TrainingRecord(
            part_voxels=voxels.reshape(vox_shape).view(bool),
            part_centroids=arrays["centroids"],
            occupancy_grids=occupancy.reshape(occ_shape).view(bool),
            surface_points=arrays["surface_points"],
            surface_part=arrays["surface_part"],
            part_labels=meta["part_labels"],
            category=meta.get("category", "unknown"),
            source=meta.get("source", ""),
            occupancy_bounds=meta["occupancy_bounds"],
            distance_grids=arrays.get("distance"),
        )
    except (KeyError, ValueError) as exc:
        raise ShapeDataError(f"{path}: inconsistent record ({exc})") from exc
