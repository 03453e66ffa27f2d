"""Does a rotated part turn in the decoded shape? The rotation check of the evaluation.

For one part of a shape (by default the largest), the check decodes the shape, rotates
the part by each angle about each world axis through its centre (the ``rotate`` op, as
a user would), decodes again, and compares the principal axes of the part's decoded
voxels (PCA of the occupied grid cells whose strongest attention is that part) with
the axes it should have: the unedited decoded axes turned by the same rotation.
Comparing decoded with decoded isolates what the decoder does with a rotated pose from
how well it reconstructs the part in the first place.

An axis is only measured where the part's shape defines it: the decoded variances
along neighbouring principal axes must differ by :data:`AXIS_SEPARATION` (a leg has
one well-defined axis, a slab its normal, a ball none), before the rotation and after
it. Why after too: where two variances sit just above the separation (an airplane's
fuselage is nearly round across), decoding noise after a turn can swap or spin those two
axes, and the check then reported up to 89° for a part that had turned: the fast
decoder's airplane "regression" of up to 11° (median at 90°) was that, while on the
principal axis it turned the parts as well as the default (median 0.3-0.5° against
0.4-1.0°). A rotation is scored on the axes the decoded part defines both before and
after it; one after which the part defines none of them is listed in ``undefined_after``
instead of being scored (a part that did not turn keeps
its shape, so that cannot hide a frozen part). The error of one rotation is
the largest angle between an expected and a decoded well-defined axis, in degrees (0
when the part turned exactly; about the edit's angle when it did not turn at all).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from splice_core.backend import DECODING_BOX, DecoderBackend
from splice_core.editor import Editor
from splice_core.plugins import PluginRegistry
from splice_core.shape import PartShape
from splice_neural.metrics.iou import grid_points
from splice_ops.rotate import RotateOp

#: Ratio between neighbouring principal variances for an axis to count as defined.
AXIS_SEPARATION = 1.5
#: Fewest decoded voxels a part needs for its axes to be measured.
MIN_VOXELS = 20
WORLD_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
ANGLES = (30.0, 60.0, 90.0)


def principal_axes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PCA of (M, 3) points -> axes (3, 3), columns by decreasing variance, and variances (3,)."""
    centred = points - points.mean(axis=0)
    variances, axes = np.linalg.eigh(centred.T @ centred / max(len(points), 1))
    order = np.argsort(variances)[::-1]
    return axes[:, order], variances[order]


def defined_axes(variances: np.ndarray, separation: float = AXIS_SEPARATION) -> list[int]:
    """Indices (into the sorted axes) of the axes the variances define."""
    v0, v1, v2 = np.maximum(variances, 1e-12)
    first, last = v0 / v1 > separation, v1 / v2 > separation
    return [k for k, ok in enumerate((first, first and last, last)) if ok]


def axis_error_degrees(expected: np.ndarray, decoded: np.ndarray, axes: Sequence[int]) -> float:
    """Largest angle (degrees) between matching columns ``axes`` of two axis sets (sign-free)."""
    if not axes:
        return float("nan")
    cosines = np.abs(np.sum(expected[:, list(axes)] * decoded[:, list(axes)], axis=0))
    return float(np.degrees(np.arccos(np.clip(cosines, 0.0, 1.0))).max())


def decoded_part_points(backend: DecoderBackend, shape: PartShape, part: int, resolution: int) -> np.ndarray:
    """Centres (M, 3) of the grid cells decoded as occupied whose strongest attention is ``part``."""
    points = grid_points(np.array([[DECODING_BOX[0]] * 3, [DECODING_BOX[1]] * 3]), resolution)
    logits, attention = backend.field(shape, with_attention=True)(points)
    owner = np.argmax(attention, axis=1)
    return points[(logits > 0) & (owner == part)]


def rotation_errors(
    backend: DecoderBackend,
    shape: PartShape,
    part: int,
    angles: Sequence[float] = ANGLES,
    axes: Sequence[str] = tuple(WORLD_AXES),
    resolution: int = 48,
    registry: PluginRegistry | None = None,
) -> dict[str, Any]:
    """The rotation check for ``part`` of ``shape``.

    Returns:
        ``{"part", "label", "defined_axes", "undefined_after", "errors": {"x30":
        degrees, ...}}``; errors are NaN when the part has fewer than
        :data:`MIN_VOXELS` decoded voxels (before or after) or its shape defines no
        axis, before or (listed in ``undefined_after``) after the rotation.
    """
    registry = registry if registry is not None else PluginRegistry()
    before = decoded_part_points(backend, shape, part, resolution)
    row: dict[str, Any] = {"part": int(part), "label": shape[part].label, "voxels": int(len(before)), "errors": {}}
    if len(before) < MIN_VOXELS:
        row["defined_axes"] = []
        row["errors"] = {f"{a}{angle:g}": float("nan") for a in axes for angle in angles}
        return row
    before_axes, variances = principal_axes(before)
    measured = defined_axes(variances)
    row["defined_axes"] = measured
    row["undefined_after"] = []
    for axis_name in axes:
        for angle in angles:
            editor = Editor(shape, registry=registry)
            editor.apply(RotateOp.name, parts=part, axis=WORLD_AXES[axis_name], degrees=angle, pivot="center")
            turned = editor.shape[part].g.rotation @ shape[part].g.rotation.T  # the applied rotation
            after = decoded_part_points(backend, editor.shape, part, resolution)
            key = f"{axis_name}{angle:g}"
            if len(after) < MIN_VOXELS:
                row["errors"][key] = float("nan")
                continue
            after_axes, after_variances = principal_axes(after)
            still = [k for k in measured if k in defined_axes(after_variances)]
            if not still:
                row["errors"][key] = float("nan")
                row["undefined_after"].append(key)
                continue
            row["errors"][key] = axis_error_degrees(turned @ before_axes, after_axes, still)
    return row


def summarize(rows: Sequence[dict[str, Any]], angles: Sequence[float] = ANGLES) -> dict[str, float]:
    """Median error per angle over every shape and axis (``"30"`` -> degrees), NaNs skipped."""
    out = {}
    for angle in angles:
        values = [v for row in rows for key, v in row["errors"].items() if key[1:] == f"{angle:g}"]
        finite = [v for v in values if np.isfinite(v)]
        out[f"{angle:g}"] = float(np.median(finite)) if finite else float("nan")
        out[f"{angle:g}_measured"] = len(finite)
    return out
