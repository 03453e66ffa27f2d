"""Edit-aware augmentation: random whole-shape and per-part similarity transforms.

:func:`sample_edit_plan` decides, for one training sample, which parts take part (a
part may be deleted or duplicated) and the similarity transform ``T_i`` (4x4,
``x -> s·R·x + t``) applied to each. The occupancy target is then recomputed exactly
from per-part occupancy, and the same ``T_i`` is applied to each predicted Gaussian
(:func:`splice_neural.model.pose.transform_gaussians`).
"""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from splice_core.geometry import axis_angle_to_matrix, similarity_matrix
from splice_neural.train.config import AugmentConfig


@attrs.frozen(eq=False)
class EditPlan:
    """Augmentation of one sample.

    Attributes:
        part_indices: (P',) int64 — the original part each slot holds (a part left out
            is deleted, a repeated index is a copy).
        part_transforms: (P', 4, 4) float64 similarity transforms, one per slot.
        edited: (P',) bool — slots that got a per-part edit (beyond the global one).
    """

    part_indices: np.ndarray
    part_transforms: np.ndarray
    edited: np.ndarray


def random_rotation(rng: np.random.Generator, max_angle: float) -> np.ndarray:
    """Rotation about a uniformly random axis by an angle uniform in [-max_angle, max_angle]."""
    axis = rng.normal(size=3)
    while np.linalg.norm(axis) < 1e-6:
        axis = rng.normal(size=3)
    return axis_angle_to_matrix(axis, rng.uniform(-max_angle, max_angle))


def _random_similarity(
    rng: np.random.Generator,
    translate: float,
    log_scale: float,
    rotate_prob: float,
    max_angle: float,
    pivot: np.ndarray,
) -> np.ndarray:
    scale = float(np.exp(rng.uniform(-log_scale, log_scale)))
    rotation = random_rotation(rng, max_angle) if rng.random() < rotate_prob else np.eye(3)
    translation = rng.uniform(-translate, translate, size=3)
    return similarity_matrix(scale, rotation, translation, pivot)


def _apply(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def sample_edit_plan(
    rng: np.random.Generator, centroids: np.ndarray, config: AugmentConfig, max_parts: int = 0
) -> EditPlan:
    """Draw the augmentation of one sample.

    Args:
        rng: random generator (the only source of randomness).
        centroids: (P, 3) part centroids in the canonical frame.
        config: augmentation ranges and probabilities.
        max_parts: keep a random subset of at most this many parts (0 = all).
    Returns:
        :class:`EditPlan`.
    """
    centroids = np.asarray(centroids, dtype=np.float64)
    n_parts = len(centroids)
    indices = np.arange(n_parts)
    if 0 < max_parts < n_parts:
        indices = np.sort(rng.choice(n_parts, size=max_parts, replace=False))
    if len(indices) >= 3 and rng.random() < config.part_drop_prob:
        indices = np.delete(indices, rng.integers(len(indices)))
    must_edit = np.zeros(len(indices), dtype=bool)
    if rng.random() < config.part_copy_prob and (max_parts == 0 or len(indices) < max_parts):
        indices = np.append(indices, indices[rng.integers(len(indices))])
        must_edit = np.append(must_edit, True)
    slots = len(indices)
    limit = config.keep_inside

    global_matrix = np.eye(4)
    if rng.random() < config.global_prob:
        global_matrix = _random_similarity(
            rng,
            config.global_translate,
            config.global_log_scale,
            config.global_rotate_prob,
            config.rotate_max_angle,
            np.zeros(3),
        )
        moved = _apply(global_matrix, centroids[indices])
        lo, hi = moved.min(axis=0), moved.max(axis=0)
        # Shift so the centroids' box lies inside [-limit, limit] (centred if too big).
        shift = np.select(
            [hi - lo > 2 * limit, lo < -limit, hi > limit],
            [-(hi + lo) / 2, -limit - lo, limit - hi],
            default=0.0,
        )
        global_matrix[:3, 3] += shift

    edited = must_edit.copy()
    if rng.random() < config.part_edit_prob:
        edited |= rng.random(slots) < config.part_select_prob
        if not edited.any():
            edited[rng.integers(slots)] = True

    transforms = np.repeat(global_matrix[None], slots, axis=0)
    for slot in np.flatnonzero(edited):
        pivot = _apply(global_matrix, centroids[indices[slot]][None])[0]
        local = _random_similarity(
            rng,
            config.part_translate,
            config.part_log_scale,
            config.part_rotate_prob,
            config.rotate_max_angle,
            pivot,
        )
        matrix = local @ global_matrix
        moved = _apply(matrix, centroids[indices[slot]][None])[0]
        matrix[:3, 3] += np.clip(moved, -limit, limit) - moved
        transforms[slot] = matrix
    return EditPlan(part_indices=indices.astype(np.int64), part_transforms=transforms, edited=edited)


def select_parts(record: Any, indices: np.ndarray) -> Any:
    """A copy of a training record holding only the parts ``indices`` (repeats = copies).

    Per-part arrays are indexed; surface samples are kept for the chosen parts and
    re-labelled with their new slot (a copied part's samples are duplicated).
    """
    indices = np.asarray(indices, dtype=np.int64)
    surface_points, surface_part = [], []
    for slot, source in enumerate(indices):
        mask = record.surface_part == source
        surface_points.append(record.surface_points[mask])
        surface_part.append(np.full(int(mask.sum()), slot, dtype=np.int64))
    distances = getattr(record, "distance_grids", None)
    per_part_extra = {} if distances is None else {"distance_grids": distances[indices]}
    return attrs.evolve(
        record,
        **per_part_extra,
        part_voxels=record.part_voxels[indices],
        part_centroids=record.part_centroids[indices],
        occupancy_grids=record.occupancy_grids[indices],
        surface_points=np.concatenate(surface_points).astype(record.surface_points.dtype),
        surface_part=np.concatenate(surface_part),
        part_labels=tuple(record.part_labels[i] for i in indices),
    )
