"""Judging a fit by its mesh, part by part.

A fit lowers the occupancy loss it optimises, but that loss can fall while the mesh gets
worse. A leg thinner than the decoder can draw breaks; a thin-shell back is worn through
with holes. Each of those mislabels little volume and leaves a mesh far from the surface
it was fitted to. So the encoder's shape and the fitted one are both meshed at
:data:`JUDGE_RESOLUTION` ³ and compared with the imported surface, in the shape's own
frame (nothing is aligned).

**Whole shape.** The Chamfer distance between each mesh and :data:`JUDGE_POINTS` of the
record's surface samples.

**Per part.** Part ``p`` scores two terms:
- *completeness*: the mean squared distance from p's own surface samples to the mesh;
- *accuracy*: the mean squared distance from the mesh samples on faces that attend most
  to p, to the whole surface.

A part keeps its fitted code where that score is lower; the others take the encoder's
back. Both terms are measured against the whole other set, so a face labelled by the
wrong neighbour still counts where it lies.

Parts attend to each other, so such a mixed shape is neither of the two. It is meshed
too, and of the encoder's, the fitted and the mixed shape, the one whose whole mesh lies
closest to the surface is returned; a tie keeps the encoder's.
"""

from __future__ import annotations

import math
from typing import Any

import attrs
import numpy as np

from splice_core.shape import PartShape

#: Grid of the meshes the judge compares, and the samples it takes of each.
JUDGE_RESOLUTION = 64
JUDGE_POINTS = 4096


@attrs.frozen
class MeshVerdict:
    """What :func:`judge_by_mesh` chose.

    Attributes:
        shape: the chosen shape.
        choice: ``"encoder"``, ``"fitted"`` or ``"partly"`` (the mixed shape).
        distances: whole-shape Chamfer distance (raw, shape units squared) of each
            candidate meshed (``encoder``, ``fitted``, and ``partly`` when the parts
            disagreed); infinite for an empty mesh.
        fitted_parts: indices of the parts whose fitted code the mixed shape holds.
    """

    shape: PartShape
    choice: str
    distances: dict[str, float]
    fitted_parts: tuple[int, ...]


@attrs.frozen
class _MeshDistances:
    """One candidate's mesh against the truth: ``whole`` Chamfer distance and (P,)
    per-part scores (completeness + accuracy, see the module notes)."""

    whole: float
    per_part: np.ndarray


def judge_by_mesh(
    backend: Any, encoder: PartShape, fitted: PartShape, truth: np.ndarray, truth_part: np.ndarray, seed: int = 0
) -> MeshVerdict:
    """Choose between the encoder's shape, the fitted one and a per-part mix of the two.

    Args:
        backend: a decoder backend (meshes are decoded with it).
        encoder: the encoder's shape; fitted: the same parts with fitted codes (same
            indices, same validity).
        truth: (M, 3) surface samples of the imported shape; truth_part: (M,) the part
            of each (an index into the shapes' parts).
        seed: seeds the mesh samples.
    Returns:
        :class:`MeshVerdict`.
    """
    n_parts = len(encoder)
    before = _distances(backend, encoder, truth, truth_part, n_parts, seed)
    after = _distances(backend, fitted, truth, truth_part, n_parts, seed)
    distances = {"encoder": before.whole, "fitted": after.whole}
    better = tuple(int(p) for p in np.flatnonzero(after.per_part < before.per_part) if encoder.parts[p].valid)
    candidates = {"encoder": encoder, "fitted": fitted}
    valid = set(encoder.valid_indices)
    if better and set(better) != valid:
        mixed = encoder.replace_parts({p: fitted.parts[p] for p in better})
        candidates["partly"] = mixed
        distances["partly"] = _distances(backend, mixed, truth, truth_part, n_parts, seed).whole
    choice = min(candidates, key=lambda name: (distances[name], name != "encoder"))
    kept = {"encoder": (), "fitted": tuple(sorted(valid)), "partly": better}[choice]
    return MeshVerdict(candidates[choice], choice, distances, kept)


def _distances(
    backend: Any, shape: PartShape, truth: np.ndarray, truth_part: np.ndarray, n_parts: int, seed: int
) -> _MeshDistances:
    import trimesh

    from splice_neural.decoding import decode_mesh
    from splice_neural.metrics.chamfer import nearest_distances

    empty = _MeshDistances(math.inf, np.full(n_parts, math.inf))
    if shape.n_valid == 0:
        return empty
    result = decode_mesh(shape, backend, resolution=JUDGE_RESOLUTION)
    if len(result.mesh.faces) == 0:
        return empty
    samples, faces = trimesh.sample.sample_surface(result.mesh, JUDGE_POINTS, seed=seed)
    to_mesh = nearest_distances(truth, samples) ** 2  # (M,) completeness, per truth sample
    to_truth = nearest_distances(samples, truth) ** 2  # (S,) accuracy, per mesh sample
    labels = result.face_part[faces] if result.face_part is not None else np.full(len(samples), -1)
    per_part = np.array(
        [_mean(to_mesh[truth_part == p]) + _mean(to_truth[labels == p]) for p in range(n_parts)], dtype=np.float64
    )
    return _MeshDistances(float(to_mesh.mean() + to_truth.mean()), per_part)


def _mean(values: np.ndarray) -> float:
    return float(values.mean()) if len(values) else 0.0
