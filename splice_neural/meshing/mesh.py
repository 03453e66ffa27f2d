"""From a field to a part-coloured triangle mesh: sample, extract, colour, split."""

from __future__ import annotations

import time
from typing import Literal

import attrs
import numpy as np
import trimesh

from splice_core.errors import InvalidValueError
from splice_neural.meshing.coarse_to_fine import DEFAULT_BAND, coarse_start, coarse_to_fine_logits
from splice_neural.meshing.corner_grid import DEFAULT_BOUNDS, BoundsLike, GridLogits, GridSpec, dense_logits
from splice_neural.meshing.field import DEFAULT_BATCH_SIZE, FieldFn, evaluate_field
from splice_neural.meshing.grid_field import GridField, face_labels_from_grid
from splice_neural.meshing.incremental import (
    DEFAULT_WEIGHT_BOUND,
    FULL_DECODE_SHARE,
    EditColumns,
    resample_after_edit,
)
from splice_neural.meshing.palette import NEUTRAL_COLOR, part_colors
from splice_neural.meshing.surface import extract_surface

MeshingMethod = Literal["coarse_to_fine", "dense"]
ColorAt = Literal["faces", "vertices", "grid"]


@attrs.frozen(eq=False)
class MeshResult:
    """A meshed field.

    Attributes:
        mesh: vertices (V, 3) float64 in world units, faces (F, 3) int64, face colours
            (F, 4) uint8 RGBA from :data:`~splice_neural.meshing.palette.PART_PALETTE`
            (neutral grey when the field gives no part weights).
        face_part: (F,) int64 part index of each face (argmax of the part weights), or
            None when the field gives no part weights.
        parts: part index -> sub-mesh of that part's faces (only parts owning faces),
            when requested with ``split_parts=True``; else None.
        grid_queries: field queries spent sampling the grid.
        color_queries: field queries spent colouring faces.
        timings: seconds per stage: ``grid``, ``surface``, ``color``, ``split``, ``total``.
        grid: the sampled grid (logits, which samples were queried, part labels when
            coloured from the grid); what :mod:`.incremental` updates after an edit.
    """

    mesh: trimesh.Trimesh
    face_part: np.ndarray | None
    parts: dict[int, trimesh.Trimesh] | None
    grid_queries: int
    color_queries: int
    timings: dict[str, float]
    grid: GridLogits | None = None

    @property
    def queries(self) -> int:
        """All field queries, grid and colour."""
        return self.grid_queries + self.color_queries


def sample_grid(
    field_fn: FieldFn,
    resolution: int,
    *,
    method: MeshingMethod = "coarse_to_fine",
    bounds: BoundsLike = DEFAULT_BOUNDS,
    level: float = 0.0,
    batch_size: int = DEFAULT_BATCH_SIZE,
    coarse_resolution: int | None = None,
    band: float = DEFAULT_BAND,
    record_labels: bool = False,
    previous: GridLogits | None = None,
    stale: np.ndarray | None = None,
    skip: np.ndarray | None = None,
    record_weights: bool = False,
    edit: EditColumns | None = None,
    weight_bound: float = DEFAULT_WEIGHT_BOUND,
    full_share: float = FULL_DECODE_SHARE,
    attention_window: float = 0.0,
) -> GridLogits:
    """Sample ``field_fn`` on the ``resolution`` grid with the chosen method.

    ``coarse_to_fine`` falls back to a dense evaluation when ``resolution`` is not
    greater than ``coarse_resolution``. See
    :func:`~splice_neural.meshing.coarse_to_fine.coarse_to_fine_logits` for the rest.

    Args:
        record_labels: also keep the argmax part per queried sample (``labels``).
        previous, stale: answer from ``previous`` wherever it queried a sample and
            ``stale`` (a bool volume of the grid's shape) is False; see
            :class:`~splice_neural.meshing.grid_field.GridField`. ``queries`` then counts
            only the points really sent to the field.
        skip: a bool volume of the grid's shape; where True the sample is
            ``EMPTY_LOGIT`` without a query (space the field is not asked about, see
            :mod:`~splice_neural.meshing.empty_space`).
        record_weights: keep the part weights of the queried samples (``weights``), what
            a later ``edit`` update needs.
        edit: instead of ``stale``, find the region to re-evaluate from the attention
            weights of the parts this edit replaced (:mod:`~splice_neural.meshing.incremental`);
            needs ``previous`` with ``weights``, and records weights.
        weight_bound: the edited parts' weight below which a sample is reused (with ``edit``).
        full_share: an ``edit`` update predicted to re-query more than this share of the
            previous decode's queries decodes in full (it would not be cheaper).
        attention_window: the decoder's attention window R in σ (0: none); with
            ``edit``, an R within the fill's core makes the update one sampler run (see
            :func:`~splice_neural.meshing.incremental.resample_after_edit`).
    """
    if method not in ("coarse_to_fine", "dense"):
        raise InvalidValueError(f"method must be 'coarse_to_fine' or 'dense', got {method!r}")
    if coarse_resolution is None:
        coarse_resolution = coarse_start(resolution)
    dense = method == "dense" or resolution <= coarse_resolution
    if edit is not None:
        if previous is None or previous.weights is None:
            raise InvalidValueError("an edit update needs the previous grid with its part weights")
        stale = np.zeros(previous.spec.shape, dtype=bool)
        record_weights = True

    def run(field: FieldFn) -> GridLogits:
        if dense:
            return dense_logits(field, resolution, bounds=bounds, batch_size=batch_size)
        return coarse_to_fine_logits(
            field,
            resolution,
            bounds=bounds,
            level=level,
            coarse_resolution=coarse_resolution,
            band=band,
            batch_size=batch_size,
            skipped=skip,
        )

    if not (record_labels or record_weights or previous is not None or skip is not None):
        return run(field_fn)
    wrapper = GridField(
        field_fn,
        GridSpec(bounds=bounds, resolution=resolution),
        record_labels=record_labels,
        record_weights=record_weights,
        previous=previous,
        stale=stale,
        skip=skip,
        track=None if edit is None else list(edit.added),
    )
    if edit is None:
        grid = run(wrapper)
    else:
        step = 1 if dense else int(resolution) // int(coarse_resolution)
        grid = resample_after_edit(
            wrapper,
            run,
            previous,
            edit,
            lattice_step=step,
            weight_bound=weight_bound,
            full_share=full_share,
            window=attention_window,
        )
    return attrs.evolve(
        grid,
        queries=wrapper.queried,
        labels=wrapper.labels,
        skipped=wrapper.skipped,
        weights=wrapper.sample_weights(grid.evaluated),
    )


def face_parts(
    field_fn: FieldFn,
    mesh: trimesh.Trimesh,
    *,
    color_at: ColorAt = "faces",
    batch_size: int = DEFAULT_BATCH_SIZE,
) -> tuple[np.ndarray | None, int]:
    """Part index of every face: argmax of the field's part weights.

    Args:
        field_fn: the field the mesh came from.
        mesh: (F,) faces to label.
        color_at: ``"faces"`` queries the weights at face centroids (F queries);
            ``"vertices"`` queries at vertices (V ≈ F / 2 queries) and takes the argmax
            of the mean of each face's three vertex weights.
        batch_size: points per field call.
    Returns:
        ((F,) int64 part indices or None when the field gives no weights, query count).
    """
    if len(mesh.faces) == 0:
        return None, 0
    if color_at == "faces":
        points = mesh.triangles_center
    elif color_at == "vertices":
        points = mesh.vertices
    else:
        raise InvalidValueError(f"color_at must be 'faces' or 'vertices', got {color_at!r}")
    weights = evaluate_field(field_fn, points, batch_size=batch_size, want_weights=True).part_weights
    if weights is None:
        return None, len(points)
    if color_at == "vertices":
        weights = weights[mesh.faces].mean(axis=1)
    return np.argmax(weights, axis=1).astype(np.int64), len(points)


def split_by_part(mesh: trimesh.Trimesh, face_part: np.ndarray) -> dict[int, trimesh.Trimesh]:
    """Sub-meshes of the faces of each part (colours kept; vertices re-indexed).

    Args:
        mesh: (F,) faces.
        face_part: (F,) int64 part index per face.
    Returns:
        part index -> trimesh.Trimesh, for each part owning at least one face.
    """
    out: dict[int, trimesh.Trimesh] = {}
    for part in np.unique(face_part):
        faces = np.flatnonzero(face_part == part)
        out[int(part)] = mesh.submesh([faces], append=True, repair=False)
    return out


def mesh_field(
    field_fn: FieldFn,
    resolution: int = 128,
    method: MeshingMethod = "coarse_to_fine",
    *,
    bounds: BoundsLike = DEFAULT_BOUNDS,
    level: float = 0.0,
    batch_size: int = DEFAULT_BATCH_SIZE,
    coarse_resolution: int | None = None,
    band: float = DEFAULT_BAND,
    color_by_part: bool = True,
    color_at: ColorAt = "faces",
    split_parts: bool = False,
    previous: GridLogits | None = None,
    stale: np.ndarray | None = None,
    skip: np.ndarray | None = None,
    record_weights: bool = False,
    edit: EditColumns | None = None,
    weight_bound: float = DEFAULT_WEIGHT_BOUND,
    full_share: float = FULL_DECODE_SHARE,
    attention_window: float = 0.0,
) -> MeshResult:
    """Mesh the ``level`` iso-surface of a field and colour its faces by part.

    Args:
        field_fn: see :data:`~splice_neural.meshing.field.FieldFn`.
        resolution: cells per axis of the sampling grid (64, 128, 256, ...).
        method: ``"coarse_to_fine"`` (queries near the surface only) or ``"dense"``.
        bounds: box to mesh, ``(lo, hi)`` or (2, 3); default [-0.55, 0.55]³.
        level: iso-level in logits (0 = probability 0.5).
        batch_size: points per field call.
        coarse_resolution: first grid of the coarse-to-fine method (default:
            :func:`~splice_neural.meshing.coarse_to_fine.coarse_start`).
        band: coarse-to-fine logit safety band (see
            :mod:`~splice_neural.meshing.coarse_to_fine`).
        color_by_part: query the part weights to colour faces; False paints every face
            neutral grey and leaves ``face_part`` None.
        color_at: where to query the part weights, see :func:`face_parts`; ``"grid"``
            takes each face's part from the grid samples at its vertices (labels kept
            while sampling: no extra queries).
        split_parts: also return one sub-mesh per part.
        previous, stale: reuse an earlier grid outside ``stale``, see :func:`sample_grid`
            and :mod:`~splice_neural.meshing.incremental`.
        skip: samples set to ``EMPTY_LOGIT`` without a query, see :func:`sample_grid`.
        record_weights, edit, weight_bound, full_share, attention_window: keep the part
            weights for a later update, and update after an edit from them; see
            :func:`sample_grid`.
    Returns:
        :class:`MeshResult`.
    """
    start = time.perf_counter()
    grid = sample_grid(
        field_fn,
        resolution,
        method=method,
        bounds=bounds,
        level=level,
        batch_size=batch_size,
        coarse_resolution=coarse_resolution,
        band=band,
        record_labels=color_by_part and color_at == "grid",
        previous=previous,
        stale=stale,
        skip=skip,
        record_weights=record_weights,
        edit=edit,
        weight_bound=weight_bound,
        full_share=full_share,
        attention_window=attention_window,
    )
    t_grid = time.perf_counter()
    mesh = extract_surface(grid, level=level)
    t_surface = time.perf_counter()

    face_part, color_queries = (None, 0)
    if color_by_part and color_at == "grid":
        face_part = face_labels_from_grid(grid.labels, grid.spec, mesh.vertices, mesh.faces)
        unknown = np.flatnonzero(face_part < 0)
        if unknown.size:  # e.g. caps on the grid boundary: ask the field there
            weights = evaluate_field(
                field_fn, mesh.triangles_center[unknown], batch_size=batch_size, want_weights=True
            ).part_weights
            color_queries = int(unknown.size)
            if weights is None:
                face_part = None
            else:
                face_part[unknown] = np.argmax(weights, axis=1)
    elif color_by_part:
        face_part, color_queries = face_parts(field_fn, mesh, color_at=color_at, batch_size=batch_size)
    colors = np.tile(NEUTRAL_COLOR, (len(mesh.faces), 1)) if face_part is None else part_colors(face_part)
    mesh.visual = trimesh.visual.ColorVisuals(mesh=mesh, face_colors=colors)
    t_color = time.perf_counter()

    parts = None
    if split_parts:
        ids = face_part if face_part is not None else np.zeros(len(mesh.faces), dtype=np.int64)
        parts = split_by_part(mesh, ids)
    end = time.perf_counter()
    return MeshResult(
        mesh=mesh,
        face_part=face_part,
        parts=parts,
        grid_queries=grid.queries,
        color_queries=color_queries,
        grid=grid,
        timings={
            "grid": t_grid - start,
            "surface": t_surface - t_grid,
            "color": t_color - t_surface,
            "split": end - t_color,
            "total": end - start,
        },
    )
