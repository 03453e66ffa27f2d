"""Validation on held-out records: volumetric IoU and the edit "ghost" fraction.

Both are measured on a ``resolution``³ grid over the record's occupancy box, against
ground truth looked up in the per-part occupancy grids (exact under edits).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from splice_neural.metrics.iou import ghost_fraction, grid_points, iou
from splice_neural.model.network import SpliceModel
from splice_neural.model.pose import transform_gaussians
from splice_neural.train.augment import similarity_matrix
from splice_neural.train.targets import part_occupancy, record_bounds

#: Translation of the ghost test: the largest part moves this far along x, towards the
#: other side of the shape.
GHOST_SHIFT = 0.25


def record_tensors(record: Any, device: torch.device) -> tuple[torch.Tensor, ...]:
    """(1, P, R, R, R) voxels, (1, P, 3) centroids, (1, P) valid of one record."""
    voxels = torch.from_numpy(np.ascontiguousarray(record.part_voxels)).to(device)[None]
    centroids = torch.as_tensor(np.asarray(record.part_centroids), dtype=torch.float32, device=device)[None]
    valid = torch.ones(centroids.shape[:2], dtype=torch.bool, device=device)
    return voxels, centroids, valid


@torch.no_grad()
def decode_record(
    model: SpliceModel,
    record: Any,
    points: np.ndarray,
    part_transforms: np.ndarray | None = None,
    chunk: int = 65536,
    bf16: bool = False,
) -> np.ndarray:
    """Occupancy logits of ``record`` (optionally edited) at ``points``.

    Args:
        model: the network.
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


def ghost_edit(record: Any) -> tuple[int, np.ndarray]:
    """The validation edit: the part with most voxels moves by ``GHOST_SHIFT`` along x.

    Returns:
        part index, (P, 4, 4) transforms (identity except that part).
    """
    sizes = np.asarray(record.part_voxels).reshape(len(record.part_centroids), -1).sum(axis=1)
    part = int(np.argmax(sizes))
    n_parts = len(sizes)
    transforms = np.tile(np.eye(4), (n_parts, 1, 1))
    direction = -1.0 if float(record.part_centroids[part][0]) > 0 else 1.0
    transforms[part] = similarity_matrix(1.0, np.eye(3), np.array([direction * GHOST_SHIFT, 0, 0]))
    return part, transforms


def evaluate_record(model: SpliceModel, record: Any, resolution: int = 64, bf16: bool = False) -> dict[str, float]:
    """IoU of the reconstruction, and IoU / ghost fraction after :func:`ghost_edit`."""
    bounds = record_bounds(record)
    points = grid_points(bounds, resolution)
    grids = np.asarray(record.occupancy_grids)
    shape3 = (resolution,) * 3
    truth_parts = part_occupancy(grids, bounds, points)
    truth = truth_parts.any(axis=0).reshape(shape3)
    decoded = (decode_record(model, record, points, bf16=bf16) > 0).reshape(shape3)
    part, transforms = ghost_edit(record)
    edited_truth = part_occupancy(grids, bounds, points, transforms).any(axis=0).reshape(shape3)
    decoded_edit = (decode_record(model, record, points, transforms, bf16=bf16) > 0).reshape(shape3)
    return {
        "iou": iou(decoded, truth),
        "edit_iou": iou(decoded_edit, edited_truth),
        "ghost": ghost_fraction(decoded_edit, truth_parts[part].reshape(shape3), edited_truth),
    }


def evaluate(model: SpliceModel, records: Sequence[Any], resolution: int = 64, bf16: bool = False) -> dict[str, float]:
    """Mean of :func:`evaluate_record` over ``records`` (NaN ghosts are skipped)."""
    rows = [evaluate_record(model, r, resolution, bf16) for r in records]
    if not rows:
        return {}
    out = {}
    for key in rows[0]:
        values = np.array([row[key] for row in rows], dtype=np.float64)
        out[key] = float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")
    out["shapes"] = float(len(rows))
    return out
