"""Distribution metrics between two sets of point clouds, all built on Chamfer distance.

* MMD-CD and COV-CD (Achlioptas et al., "Learning Representations and Generative Models
  for 3D Point Clouds"): how close each reference is to its nearest sample, and how
  many references are some sample's nearest one.
* 1-NNA-CD (Yang et al., PointFlow): leave-one-out accuracy of a 1-nearest-neighbour
  classifier telling samples from references in their union; 0.5 when the two sets are
  indistinguishable, 1.0 when every cloud's nearest neighbour is in its own set.

Every cloud is normalised on its own first (centroid at the origin, largest bounding-box
side 1, :func:`splice_neural.metrics.normalize_points`), so the metrics compare form,
not placement or size. Distances are ``1000 × CD`` as everywhere in the project.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from splice_neural.metrics import chamfer_distance_x1000, normalize_points


def _prepared(clouds: Sequence[np.ndarray], normalize: bool) -> list[np.ndarray]:
    return [normalize_points(p)[0] if normalize else np.asarray(p, np.float64) for p in clouds]


def pairwise_chamfer_x1000(a: Sequence[np.ndarray], b: Sequence[np.ndarray], normalize: bool = True) -> np.ndarray:
    """Chamfer distances ×1000 between every cloud of ``a`` and every cloud of ``b``.

    Args:
        a, b: clouds, each (N_i, 3) float (sizes may differ).
        normalize: normalise each cloud first (see the module docstring).
    Returns:
        (len(a), len(b)) float64.
    """
    a, b = _prepared(a, normalize), _prepared(b, normalize)
    return np.array([[chamfer_distance_x1000(x, y) for y in b] for x in a], dtype=np.float64).reshape(len(a), len(b))


def _self_distances(clouds: list[np.ndarray]) -> np.ndarray:
    """(n, n) symmetric CD ×1000 of already prepared clouds, each pair computed once."""
    n = len(clouds)
    out = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            out[i, j] = out[j, i] = chamfer_distance_x1000(clouds[i], clouds[j])
    return out


def mmd_cov_from_distances(cross: np.ndarray) -> dict[str, float]:
    """MMD-CD and COV-CD from the (samples, references) distance matrix (both non-empty).

    MMD: mean over references of the distance to the closest sample (lower is better).
    COV: share of references that are the closest reference of at least one sample.
    """
    return {
        "mmd_cd_x1000": float(cross.min(axis=0).mean()),
        "cov_cd": float(len(set(cross.argmin(axis=1).tolist())) / cross.shape[1]),
    }


def expected_mmd_of_draws(cross: np.ndarray, draws: int) -> float:
    """Expected MMD-CD of ``draws`` clouds drawn uniformly, with replacement, from a pool.

    What a generator that only repeats its training shapes would score on average: the
    pool is the training split and ``cross`` its distances to the references. Exact, not
    sampled: for one reference with the pool's distances sorted ``d_1 <= ... <= d_n``, the
    nearest of ``draws`` independent draws is ``d_k`` with probability
    ``((n - k + 1) / n)^draws - ((n - k) / n)^draws``; MMD is the mean over references.

    Args:
        cross: (pool, references) distances, both non-empty.
        draws: clouds drawn, >= 1.
    Returns:
        the expected MMD-CD (same units as ``cross``).
    """
    if draws < 1:
        raise ValueError(f"draws must be >= 1, got {draws}")
    pool = cross.shape[0]
    ranked = np.sort(np.asarray(cross, np.float64), axis=0)  # (pool, references)
    left = (pool - np.arange(pool + 1)) / pool  # share of the pool at or beyond rank k
    nearest_is_k = left[:-1] ** draws - left[1:] ** draws  # (pool,), sums to 1
    return float((nearest_is_k[:, None] * ranked).sum(axis=0).mean())


def one_nna_from_distances(within_samples: np.ndarray, cross: np.ndarray, within_references: np.ndarray) -> float:
    """1-NNA from the three distance blocks of the union (samples first, then references).

    Args:
        within_samples: (n, n); cross: (n, m) samples to references; within_references: (m, m).
    Returns:
        share of the ``n + m`` clouds whose nearest other cloud is in their own set, in [0, 1].
        Exact ties go to the cloud listed first (a sample), as ``argmin`` does.
    """
    full = np.block([[within_samples, cross], [cross.T, within_references]]).astype(np.float64)
    np.fill_diagonal(full, np.inf)  # leave-one-out: a cloud is not its own neighbour
    is_sample = np.arange(len(full)) < len(within_samples)
    return float(np.mean(is_sample[full.argmin(axis=1)] == is_sample))


def mmd_cov_cd(samples: Sequence[np.ndarray], references: Sequence[np.ndarray], normalize: bool = True) -> dict:
    """MMD-CD and COV-CD of ``samples`` against ``references`` (see the module docstring).

    Returns:
        ``mmd_cd_x1000``, ``cov_cd`` (NaN when either set is empty), ``samples``, ``references``.
    """
    scores = {"mmd_cd_x1000": float("nan"), "cov_cd": float("nan")}
    if len(samples) and len(references):
        scores = mmd_cov_from_distances(pairwise_chamfer_x1000(samples, references, normalize))
    return scores | {"samples": len(samples), "references": len(references)}


def one_nna(samples: Sequence[np.ndarray], references: Sequence[np.ndarray], normalize: bool = True) -> float:
    """1-NNA-CD of ``samples`` against ``references`` in [0, 1] (NaN when either set is empty)."""
    return set_scores(samples, references, normalize)["one_nna_cd"]


def set_scores(
    samples: Sequence[np.ndarray], references: Sequence[np.ndarray], normalize: bool = True
) -> dict[str, Any]:
    """MMD-CD, COV-CD and 1-NNA-CD of ``samples`` against ``references``, sharing one
    computation of the sample-to-reference distances.

    Returns:
        ``mmd_cd_x1000``, ``cov_cd``, ``one_nna_cd`` (NaN when either set is empty),
        ``samples``, ``references`` (the set sizes).
    """
    out: dict[str, Any] = {"mmd_cd_x1000": float("nan"), "cov_cd": float("nan"), "one_nna_cd": float("nan")}
    if len(samples) and len(references):
        a, b = _prepared(samples, normalize), _prepared(references, normalize)
        cross = pairwise_chamfer_x1000(a, b, normalize=False)
        out = mmd_cov_from_distances(cross) | {
            "one_nna_cd": one_nna_from_distances(_self_distances(a), cross, _self_distances(b))
        }
    return out | {"samples": len(samples), "references": len(references)}
