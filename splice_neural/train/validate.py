"""Validation on held-out records during training: volumetric IoU and the edit "ghost".

The protocol is :mod:`splice_neural.fidelity`'s (the same ``move`` edit and ghost
measure as ``splice eval`` and the report), on a ``resolution``³ grid over the record's
occupancy box, against exact ground truth from the per-part occupancy grids.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from splice_neural.fidelity import evaluate_record as evaluate_fidelity


def evaluate_record(model: Any, record: Any, resolution: int = 64, bf16: bool = False) -> dict[str, float]:
    """``iou`` of the reconstruction; ``edit_iou`` and ``ghost`` after the protocol's move."""
    row = evaluate_fidelity(model, record, resolution, edits=("move",), bf16=bf16)
    return {"iou": row["iou"], "edit_iou": row["move"], "ghost": row["ghost"]}


def evaluate(model: Any, records: Sequence[Any], resolution: int = 64, bf16: bool = False) -> dict[str, float]:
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
