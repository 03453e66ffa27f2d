"""The evaluation's edits, each with its exact ground truth.

An :class:`EvalEdit` is an edit the product applies (an op name and parameters for
:class:`~splice_core.editor.Editor`) together with what it does to the ground truth:
a list of :class:`TruthPart` — one per part of the edited shape — each a per-part
occupancy grid (and its surface samples) with a similarity transform. So the edited
ground truth is ``OR_i occ_i(T_i^-1 x)`` (docs/architecture.md, "Edit-aware targets"),
evaluated without re-voxelizing.

Two ground truths, as in :mod:`splice_neural.fidelity` (``truth``): ``"voxels"``, the
nearest occupancy cell (fat by up to half a cell), and ``"surface"``, the sub-voxel
surface of the record's signed distance grids (a cache prepared with ``--distance-grids``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import attrs
import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.geometry import similarity_matrix
from splice_core.shape import PartShape
from splice_neural.data.record_query import occupancy_under_transforms
from splice_neural.fidelity import (
    COPY_OFFSET,
    MOVE_OFFSET,
    ROTATE_DEGREES,
    SCALE_FACTOR,
    TRANSFORM_EDITS,
    check_truth,
    edit_matrix,
    largest_part,
    towards_centre,
)
from splice_ops.copy import CopyOp
from splice_ops.delete import DeleteOp
from splice_ops.mix import MixOp

#: The built-in ops the evaluation covers, in table order.
EVAL_OPS = (*TRANSFORM_EDITS, CopyOp.name, DeleteOp.name, MixOp.name)
#: Name under which ``mix`` finds the donor shape among the editor's references.
DONOR = "donor"


@attrs.frozen(eq=False)
class TruthPart:
    """One ground-truth part: grid (G, G, G) bool over ``bounds`` (2, 3), surface samples
    (M, 3), and the (4, 4) similarity placing it in the edited shape.

    With ``distance_grid`` (G, G, G) and ``distance_box`` (2, 3) (its part's band box,
    :mod:`splice_neural.data.distance_grid`), occupancy is the sub-voxel surface truth.
    """

    grid: np.ndarray
    bounds: np.ndarray
    surface: np.ndarray
    transform: np.ndarray = attrs.field(factory=lambda: np.eye(4))
    distance_grid: np.ndarray | None = None
    distance_box: np.ndarray | None = None

    def occupancy(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool occupancy at (N, 3) points after the transform."""
        surface = self.distance_grid is not None
        return occupancy_under_transforms(
            self.grid[None],
            self.bounds,
            points,
            self.transform[None],
            part_boxes=self.distance_box[None] if surface else None,
            distance_grids=self.distance_grid[None] if surface else None,
        )[0]

    def placed_surface(self) -> np.ndarray:
        """(M, 3) surface samples after the transform."""
        return self.surface @ self.transform[:3, :3].T + self.transform[:3, 3]


def truth_parts(record: Any, truth: str = "voxels") -> list[TruthPart]:
    """Every part of a training record, untransformed, against ``truth`` (one of :data:`splice_neural.fidelity.TRUTHS`).

    Raises:
        InvalidValueError: an unknown truth, or ``"surface"`` for a record without
            distance grids.
    """
    check_truth(truth, record)
    grids = np.asarray(record.occupancy_grids)
    surface = np.asarray(record.surface_points, dtype=np.float64)
    owner = np.asarray(record.surface_part)
    bounds = np.asarray(record.occupancy_bounds, dtype=np.float64)
    distances = np.asarray(record.distance_grids) if truth == "surface" else [None] * len(grids)
    boxes = np.asarray(record.distance_boxes, dtype=np.float64) if truth == "surface" else [None] * len(grids)
    return [
        TruthPart(grids[i], bounds, surface[owner == i], distance_grid=distances[i], distance_box=boxes[i])
        for i in range(len(grids))
    ]


def union_occupancy(parts: Sequence[TruthPart], points: np.ndarray) -> np.ndarray:
    """(N,) bool: inside any of ``parts``."""
    out = np.zeros(len(points), dtype=bool)
    for part in parts:
        out |= part.occupancy(points)
    return out


def union_surface(parts: Sequence[TruthPart]) -> np.ndarray:
    """(M, 3) all parts' placed surface samples."""
    return np.concatenate([p.placed_surface() for p in parts]) if parts else np.zeros((0, 3))


@attrs.frozen(eq=False)
class EvalEdit:
    """An op as the product runs it, and its ground truth.

    Attributes:
        op, params: for ``Editor.apply(op, **params)``.
        edited: indices into the edited ground truth of the parts the edit touched
            (their region is excluded from leakage).
        truth: the edited ground truth, one :class:`TruthPart` per part.
        removed: the ground-truth parts the edit moved away or deleted, at their
            original place (for the ghost fraction; empty when nothing was vacated).
    """

    op: str
    params: dict[str, Any]
    edited: tuple[int, ...]
    truth: list[TruthPart]
    removed: list[TruthPart]


def make_edit(
    op: str, shape: PartShape, record: Any, donor: tuple[PartShape, Any] | None = None, truth: str = "voxels"
) -> EvalEdit:
    """The evaluation's ``op`` on the record's largest part, with its ground truth (``truth``, see module notes).

    Amounts are :mod:`splice_neural.fidelity`'s (move 0.15 along x towards the centre
    line; rotate 30° about y; scale ×1.3 about the part's Gaussian centre, the op's
    default pivot; copy at 0.25 x towards the centre); delete; mix appends the donor's
    largest part where it sits.
    """
    parts = truth_parts(record, truth)
    index = largest_part(record)
    centre = np.asarray(shape.parts[index].g.center, dtype=np.float64)
    direction = towards_centre(centre[0])
    if op in TRANSFORM_EDITS:
        params: dict[str, Any] = {
            "move": {"offset": (direction * MOVE_OFFSET, 0.0, 0.0)},
            "rotate": {"axis": (0.0, 1.0, 0.0), "degrees": ROTATE_DEGREES},
            "scale": {"factors": SCALE_FACTOR},
        }[op]
        truth = list(parts)
        truth[index] = attrs.evolve(parts[index], transform=edit_matrix(op, centre))
        return EvalEdit(op, {"parts": index, **params}, (index,), truth, [parts[index]])
    if op == CopyOp.name:
        offset = (direction * COPY_OFFSET, 0.0, 0.0)
        copy = attrs.evolve(parts[index], transform=similarity_matrix(1.0, np.eye(3), np.asarray(offset)))
        return EvalEdit(op, {"parts": index, "offset": offset}, (index, len(parts)), [*parts, copy], [])
    if op == DeleteOp.name:
        return EvalEdit(op, {"parts": index}, (), [p for i, p in enumerate(parts) if i != index], [parts[index]])
    if op == MixOp.name:
        if donor is None:
            raise InvalidValueError("mix needs a donor (shape, record)")
        donor_record = donor[1]
        take = largest_part(donor_record)
        params = {"source": DONOR, "take": take, "fit": "none"}
        return EvalEdit(op, params, (len(parts),), [*parts, truth_parts(donor_record, truth)[take]], [])
    raise InvalidValueError(f"unknown evaluation op {op!r}; expected one of {EVAL_OPS}")
