"""Reconstruction and edit fidelity of one record: the one protocol every evaluation uses.

Training validation (:mod:`splice_neural.train.validate`), ``splice eval``
(:mod:`splice_apps.evaluation.fidelity`) and the report's edit table
(:mod:`splice_apps.evaluation.edits`) all take their edits from here:

* the edited part is the one with most encoder voxels (:func:`largest_part`);
* ``move``: :data:`MOVE_OFFSET` along x towards the shape's centre line; the **ghost**
  fraction is measured after this move (the fraction of the part's vacated volume, not
  covered by the edited ground truth, still decoded as occupied);
* ``rotate``: :data:`ROTATE_DEGREES` about y around the part's centre;
* ``scale``: ×:data:`SCALE_FACTOR` about the part's centre.

Ground truth is exact under edits: ``OR_i occ_i(T_i⁻¹ x)`` from the per-part grids
(:func:`~splice_neural.data.record_query.part_occupancy`), read one of two
ways (``truth``):

* ``"voxels"``: the nearest cell of the occupancy grids. A cell the surface passes
  through counts as inside, so this truth is fat by up to half a cell on every side: on
  the real test split its volume is 1.5× the surface's (chairs: IoU 0.665 against the
  ``surface`` truth, tables 0.607, airplanes 0.610; partnet_3223 0.285).
* ``"surface"``: the sign of the trilinearly interpolated signed distance grids (the
  sub-voxel targets the network trains on; the record must have them, see
  ``splice data prepare --distance-grids``). Their surface is CD 0.08 from the real
  mesh against 0.23 for the voxels (``docs/training/diagnosis``), so this is the truth
  to measure against; ``"voxels"`` stays for records without distance grids and for
  comparison with numbers measured before it. Here the
network decodes the record directly (encoder → Gaussians transformed → decoder, dense
grid); the report also runs the same edits through the editor's ops and a backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from splice_core.errors import InvalidValueError
from splice_core.geometry import axis_angle_to_matrix, similarity_matrix
from splice_neural.data.record_query import part_occupancy
from splice_neural.metrics.iou import ghost_fraction, grid_points, iou
from splice_neural.model.pose import transform_gaussians
from splice_neural.train.targets import record_bounds
from splice_ops.move import MoveOp
from splice_ops.rotate import RotateOp
from splice_ops.scale import ScaleOp

#: Translation of the ``move`` edit (and the ghost test), along x towards the centre line.
MOVE_OFFSET = 0.15
#: Rotation of the ``rotate`` edit, about +y through the part's centre.
ROTATE_DEGREES = 30.0
#: Uniform factor of the ``scale`` edit, about the part's centre.
SCALE_FACTOR = 1.3
#: Offset of the report's ``copy`` edit, along x towards the centre line.
COPY_OFFSET = 0.25
#: The edits :func:`evaluate_record` can apply (named as the ops that make them).
TRANSFORM_EDITS = (MoveOp.name, RotateOp.name, ScaleOp.name)
#: How the ground truth is read (see module notes).
TRUTHS = ("voxels", "surface")


def check_truth(truth: str, record: Any) -> None:
    """Raise :class:`InvalidValueError` for an unknown ``truth`` or ``"surface"`` without distance grids."""
    if truth not in TRUTHS:
        raise InvalidValueError(f"truth must be one of {', '.join(TRUTHS)}, got {truth!r}")
    if truth == "surface" and getattr(record, "distance_grids", None) is None:
        raise InvalidValueError(
            f"{getattr(record, 'source', '') or 'record'}: truth 'surface' needs signed distance grids "
            "(prepare the data cache with --distance-grids), or use truth 'voxels'"
        )


def part_truth(record: Any, points: np.ndarray, transforms: np.ndarray | None, truth: str) -> np.ndarray:
    """(P, N) bool: is ``points[n]`` inside part ``p`` after ``transforms[p]`` (None: unedited)."""
    return part_occupancy(record, points, transforms, use_distance=truth == "surface")


def largest_part(record: Any) -> int:
    """Index of the part with the most encoder voxels (the one every edit acts on)."""
    sizes = np.asarray(record.part_voxels).reshape(len(record.part_centroids), -1).sum(axis=1)
    return int(np.argmax(sizes))


def towards_centre(centre_x: float) -> float:
    """-1 or +1: the x direction from a part at ``centre_x`` towards the centre line."""
    return -1.0 if centre_x > 0 else 1.0


def edit_matrix(edit: str, centre: np.ndarray) -> np.ndarray:
    """(4, 4) similarity of ``edit`` (one of :data:`TRANSFORM_EDITS`) for a part centred at ``centre``."""
    centre = np.asarray(centre, dtype=np.float64)
    if edit == MoveOp.name:
        return similarity_matrix(1.0, np.eye(3), np.array([towards_centre(centre[0]) * MOVE_OFFSET, 0.0, 0.0]))
    if edit == RotateOp.name:
        rotation = axis_angle_to_matrix(np.array([0.0, 1.0, 0.0]), np.deg2rad(ROTATE_DEGREES))
        return similarity_matrix(1.0, rotation, np.zeros(3), pivot=centre)
    if edit == ScaleOp.name:
        return similarity_matrix(SCALE_FACTOR, np.eye(3), np.zeros(3), pivot=centre)
    raise InvalidValueError(f"unknown edit {edit!r}; expected one of {TRANSFORM_EDITS}")


def edit_transforms(record: Any, edits: Sequence[str] = TRANSFORM_EDITS) -> tuple[int, dict[str, np.ndarray]]:
    """The edited part and, per edit, (P, 4, 4) transforms (identity except that part)."""
    part = largest_part(record)
    centre = np.asarray(record.part_centroids[part], dtype=np.float64)
    identity = np.tile(np.eye(4), (len(record.part_centroids), 1, 1))
    out = {}
    for edit in edits:
        transforms = identity.copy()
        transforms[part] = edit_matrix(edit, centre)
        out[edit] = transforms
    return part, out


def record_tensors(record: Any, device: torch.device) -> tuple[torch.Tensor, ...]:
    """(1, P, R, R, R) voxels, (1, P, 3) centroids, (1, P) valid of one record."""
    voxels = torch.from_numpy(np.ascontiguousarray(record.part_voxels)).to(device)[None]
    centroids = torch.as_tensor(np.asarray(record.part_centroids), dtype=torch.float32, device=device)[None]
    valid = torch.ones(centroids.shape[:2], dtype=torch.bool, device=device)
    return voxels, centroids, valid


@torch.no_grad()
def decode_record(
    model: Any,
    record: Any,
    points: np.ndarray,
    part_transforms: np.ndarray | None = None,
    chunk: int = 65536,
    bf16: bool = False,
) -> np.ndarray:
    """Occupancy logits of ``record`` (optionally edited) at ``points``.

    Args:
        model: a :class:`~splice_neural.model.network.SpliceModel`.
        record: a training record.
        points: (K, 3) query points.
        part_transforms: (P, 4, 4) edits applied to the parts' Gaussians, or None.
    Returns:
        (K,) float32 logits.
    """
    device = next(model.parameters()).device
    voxels, centroids, valid = record_tensors(record, device)
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
        z, g = model.encode(voxels, centroids, valid)
        if part_transforms is not None:
            with torch.autocast(device.type, enabled=False):
                g = transform_gaussians(g, torch.as_tensor(part_transforms, dtype=torch.float32, device=device)[None])
        h = model.embed(z, g, valid)
        out = []
        for start in range(0, len(points), chunk):
            batch = torch.as_tensor(points[start : start + chunk], dtype=torch.float32, device=device)
            logits, _ = model.decode(h, valid, batch[None])
            out.append(logits[0].float().cpu().numpy())
    return np.concatenate(out)


def _measurement_grid(
    record: Any, resolution: int, grid_sample: int | None, seed: int, truth: str
) -> tuple[np.ndarray, np.ndarray]:
    """The measured points (N, 3) (the ``resolution``³ cell centres, or ``grid_sample`` of
    them drawn with ``seed``) and every part's unedited ``truth`` there (P, N)."""
    check_truth(truth, record)
    points = grid_points(record_bounds(record), resolution)
    if grid_sample is not None and grid_sample < len(points):
        points = points[np.random.default_rng(seed).choice(len(points), grid_sample, replace=False)]
    return points, part_truth(record, points, None, truth)


def evaluate_record(
    model: Any,
    record: Any,
    resolution: int = 64,
    edits: Sequence[str] = TRANSFORM_EDITS,
    bf16: bool = False,
    grid_sample: int | None = None,
    seed: int = 0,
    truth: str = "voxels",
) -> dict[str, float]:
    """``iou`` of the reconstruction, the IoU of each edit in ``edits`` (keyed by its name)
    and, when ``move`` is among them, the ``ghost`` fraction after the move.

    With ``grid_sample`` the metrics are computed on that many points drawn uniformly
    (seeded) from the ``resolution``³ grid: an unbiased estimate at a fraction of the cost.
    ``truth``: ``"voxels"`` or ``"surface"`` (see module notes).
    """
    points, truth_parts = _measurement_grid(record, resolution, grid_sample, seed, truth)
    row = {"iou": iou(decode_record(model, record, points, bf16=bf16) > 0, truth_parts.any(axis=0))}
    part, transforms = edit_transforms(record, edits)
    for name, t in transforms.items():
        edited_truth = part_truth(record, points, t, truth).any(axis=0)
        decoded = decode_record(model, record, points, t, bf16=bf16) > 0
        row[name] = iou(decoded, edited_truth)
        if name == MoveOp.name:
            row["ghost"] = ghost_fraction(decoded, truth_parts[part], edited_truth)
    return row


def evaluate_shape(
    backend: Any,
    shape: Any,
    record: Any,
    resolution: int = 64,
    edits: Sequence[str] = TRANSFORM_EDITS,
    grid_sample: int | None = None,
    seed: int = 0,
    truth: str = "voxels",
) -> dict[str, float]:
    """:func:`evaluate_record` for a given shape of the record (e.g. a fitted one), decoded
    by ``backend`` and edited by the editor's ops, as a user's shape is.

    The edits pivot on the part's Gaussian centre (the ops' default), and the ground
    truth moves the part's geometry by the same similarity.
    """
    from splice_core.editor import Editor

    points, truth_parts = _measurement_grid(record, resolution, grid_sample, seed, truth)

    def occupied(state: Any) -> np.ndarray:
        return backend.field(state, with_attention=False)(points)[0] > 0

    row = {"iou": iou(occupied(shape), truth_parts.any(axis=0))}
    part = largest_part(record)
    centre = np.asarray(shape[part].g.center, dtype=np.float64)
    for name in edits:
        matrix = edit_matrix(name, centre)
        params = {
            MoveOp.name: {"offset": tuple(matrix[:3, 3])},
            RotateOp.name: {"axis": (0.0, 1.0, 0.0), "degrees": ROTATE_DEGREES},
            ScaleOp.name: {"factors": SCALE_FACTOR},
        }[name]
        editor = Editor(shape)
        editor.apply(name, parts=part, **params)
        transforms = np.tile(np.eye(4), (record.n_parts, 1, 1))
        transforms[part] = matrix
        edited_truth = part_truth(record, points, transforms, truth).any(axis=0)
        decoded = occupied(editor.shape)
        row[name] = iou(decoded, edited_truth)
        if name == MoveOp.name:
            row["ghost"] = ghost_fraction(decoded, truth_parts[part], edited_truth)
    return row
