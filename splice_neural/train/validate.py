"""Validation on held-out records during training: volumetric IoU and the edit "ghost".

The protocol is :mod:`splice_neural.fidelity`'s (the same ``move`` edit and ghost
measure as ``splice eval`` and the report), on a ``resolution``³ grid over the record's
occupancy box, against exact ground truth from the per-part grids: the nearest occupancy
cell (``iou``, ``edit_iou``, ``ghost``) and, when asked for, the sub-voxel surface of the
signed distance grids (the same keys prefixed ``surface_``). A network trained on
sub-voxel targets should be judged by the second: the voxel truth is fat by up to half a
cell, so it scores a correct thin part lower than a fat one (on eight real training
chairs, ten minutes of fine-tuning took the surface IoU from 0.51 to 0.73 while the
voxel IoU moved from 0.60 to 0.61).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from splice_neural.fidelity import evaluate_record as evaluate_fidelity


def evaluate_record(
    model: Any, record: Any, resolution: int = 64, bf16: bool = False, truths: Sequence[str] = ("voxels",)
) -> dict[str, float]:
    """``iou`` of the reconstruction; ``edit_iou`` and ``ghost`` after the protocol's move;
    for every truth after the first (:data:`~splice_neural.fidelity.TRUTHS`), the same
    three prefixed by its name."""
    out: dict[str, float] = {}
    for index, truth in enumerate(truths):
        row = evaluate_fidelity(model, record, resolution, edits=("move",), bf16=bf16, truth=truth)
        prefix = "" if index == 0 else f"{truth}_"
        out |= {f"{prefix}iou": row["iou"], f"{prefix}edit_iou": row["move"], f"{prefix}ghost": row["ghost"]}
    return out


def validation_truths(records: Sequence[Any], subvoxel_targets: bool) -> tuple[str, ...]:
    """``("voxels", "surface")`` for a network trained on sub-voxel targets whose records
    all have distance grids, else ``("voxels",)``."""
    if subvoxel_targets and records and all(getattr(r, "distance_grids", None) is not None for r in records):
        return ("voxels", "surface")
    return ("voxels",)


def evaluate(
    model: Any,
    records: Sequence[Any],
    resolution: int = 64,
    bf16: bool = False,
    truths: Sequence[str] = ("voxels",),
) -> dict[str, float]:
    """Mean of :func:`evaluate_record` over ``records`` (NaN ghosts are skipped)."""
    rows = [evaluate_record(model, r, resolution, bf16, truths) for r in records]
    if not rows:
        return {}
    out = {}
    for key in rows[0]:
        values = np.array([row[key] for row in rows], dtype=np.float64)
        out[key] = float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")
    out["shapes"] = float(len(rows))
    return out
