"""Collate training records into one padded, augmented batch of tensors."""

from __future__ import annotations

import contextlib
import functools
import weakref
from collections.abc import Callable, Sequence
from typing import Any

import attrs
import numpy as np
import torch

from splice_core.errors import InvalidValueError
from splice_neural.train.augment import sample_edit_plan, select_parts
from splice_neural.train.config import TrainConfig
from splice_neural.train.targets import voxel_moments

#: ``sampler(record, rng, part_transforms=..., n_uniform=..., n_surface=..., sigma=...)``
#: -> points (N, 3) float32, occ (N,) float32, part (N,) int64 — the contract of
#: ``splice_neural.data.record.sample_training_points``.
Sampler = Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]


def default_sampler(subvoxel_targets: bool = False) -> Sampler:
    """``splice_neural.data.record.sample_training_points`` (imported when first needed);
    with ``subvoxel_targets`` its labels come from the records' signed distance grids."""
    from splice_neural.data.record import sample_training_points

    if subvoxel_targets:
        return functools.partial(sample_training_points, use_distance=True)
    return sample_training_points


@attrs.frozen(eq=False)
class TrainingBatch:
    """A padded batch of B augmented samples with P part slots and N query points.

    Attributes:
        part_voxels: (B, P, R, R, R) bool encoder input (canonical, un-edited parts).
        centroids: (B, P, 3) float32 voxel-cube centres (canonical frame).
        valid: (B, P) bool, False for padding.
        voxel_mean: (B, P, 3) float32 mean of each part's voxel coordinates.
        voxel_cov: (B, P, 3, 3) float32 covariance of those coordinates.
        part_transforms: (B, P, 4, 4) float32 edit applied to each part (and its Gaussian).
        points: (B, N, 3) float32 query points in the edited frame.
        occupancy: (B, N) float32 exact target after the edit.
        point_part: (B, N) int64 slot of the part containing the point, -1 if none.
        point_weight: (B, N) float32, 0 for padded points.
        ellipsoid_target: (B,) bool, samples whose target is replaced by the union of
            their predicted ellipsoids.
    """

    part_voxels: torch.Tensor
    centroids: torch.Tensor
    valid: torch.Tensor
    voxel_mean: torch.Tensor
    voxel_cov: torch.Tensor
    part_transforms: torch.Tensor
    points: torch.Tensor
    occupancy: torch.Tensor
    point_part: torch.Tensor
    point_weight: torch.Tensor
    ellipsoid_target: torch.Tensor

    def to(self, device: torch.device | str) -> TrainingBatch:
        """Move every tensor to ``device``."""
        return TrainingBatch(**{f.name: getattr(self, f.name).to(device) for f in attrs.fields(TrainingBatch)})


class MomentCache:
    """Per-record voxel moments (:func:`voxel_moments`), computed once per record object.

    Held weakly, so records dropped by the dataset are dropped here too. Thread-safe
    enough for one prefetch thread (a race only computes the same value twice).
    """

    def __init__(self) -> None:
        self._cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def get(self, record: Any) -> tuple[np.ndarray, np.ndarray]:
        """(P, 3) means and (P, 3, 3) covariances of ``record``'s part voxels."""
        try:
            return self._cache[record]
        except (KeyError, TypeError):
            pass
        moments = voxel_moments(np.asarray(record.part_voxels), np.asarray(record.part_centroids))
        with contextlib.suppress(TypeError):  # not weak-referenceable: just don't cache
            self._cache[record] = moments
        return moments


def build_batch(
    records: Sequence[Any],
    rng: np.random.Generator,
    config: TrainConfig,
    sampler: Sampler,
    moments: MomentCache | None = None,
) -> TrainingBatch:
    """Augment and sample each record, then pad to a common part and point count.

    Args:
        records: training records (``TrainingRecord`` or the synthetic stand-in).
        rng: the only source of randomness.
        config: batch sizes, augmentation, voxel resolution.
        sampler: point sampler (see :data:`Sampler`).
        moments: optional cache of per-record voxel moments.
    """
    moments = moments or MomentCache()
    resolution = config.model.voxel_resolution
    samples = []
    for record in records:
        voxels = np.asarray(record.part_voxels)
        if voxels.shape[1:] != (resolution,) * 3:
            raise InvalidValueError(
                f"record {getattr(record, 'source', '?')}: part voxels are {voxels.shape[1:]}, "
                f"the model expects {(resolution,) * 3} (ModelConfig.voxel_resolution)"
            )
        centroids = np.asarray(record.part_centroids, dtype=np.float64)
        plan = sample_edit_plan(rng, centroids, config.augment, config.max_parts)
        identity_order = len(plan.part_indices) == len(centroids) and np.array_equal(
            plan.part_indices, np.arange(len(centroids))
        )
        sub = record if identity_order else select_parts(record, plan.part_indices)
        points, occ, part = sampler(
            sub,
            rng,
            part_transforms=plan.part_transforms,
            n_uniform=config.n_uniform,
            n_surface=config.n_surface,
            sigma=config.surface_sigma,
        )
        all_mean, all_cov = moments.get(record)
        mean, cov = all_mean[plan.part_indices], all_cov[plan.part_indices]
        samples.append(
            (
                voxels[plan.part_indices],
                centroids[plan.part_indices],
                mean,
                cov,
                plan.part_transforms,
                points,
                occ,
                part,
            )
        )

    batch = len(samples)
    n_parts = max(len(s[0]) for s in samples)
    n_points = max(len(s[5]) for s in samples)
    part_voxels = np.zeros((batch, n_parts) + (resolution,) * 3, dtype=bool)
    cents = np.zeros((batch, n_parts, 3), np.float32)
    valid = np.zeros((batch, n_parts), bool)
    means = np.zeros((batch, n_parts, 3), np.float32)
    covs = np.tile(np.eye(3, dtype=np.float32), (batch, n_parts, 1, 1))
    transforms = np.tile(np.eye(4, dtype=np.float32), (batch, n_parts, 1, 1))
    points = np.zeros((batch, n_points, 3), np.float32)
    occupancy = np.zeros((batch, n_points), np.float32)
    point_part = np.full((batch, n_points), -1, np.int64)
    weight = np.zeros((batch, n_points), np.float32)
    for b, (vox, cen, mean, cov, tra, pts, occ, part) in enumerate(samples):
        p, n = len(vox), len(pts)
        part_voxels[b, :p] = vox
        cents[b, :p] = cen
        valid[b, :p] = True
        means[b, :p] = mean
        covs[b, :p] = cov
        transforms[b, :p] = tra
        points[b, :n] = pts
        occupancy[b, :n] = occ
        point_part[b, :n] = part
        weight[b, :n] = 1.0
    ellipsoid = rng.random(batch) < config.augment.ellipsoid_target_prob
    return TrainingBatch(
        part_voxels=torch.from_numpy(part_voxels),
        centroids=torch.from_numpy(cents),
        valid=torch.from_numpy(valid),
        voxel_mean=torch.from_numpy(means),
        voxel_cov=torch.from_numpy(covs),
        part_transforms=torch.from_numpy(transforms),
        points=torch.from_numpy(points),
        occupancy=torch.from_numpy(occupancy),
        point_part=torch.from_numpy(point_part),
        point_weight=torch.from_numpy(weight),
        ellipsoid_target=torch.from_numpy(ellipsoid),
    )
