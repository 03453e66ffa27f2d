"""Earth mover's distance on equal-size point sets (docs/architecture.md, "Evaluation protocol").

``EMD(A, B) = min_σ (1/N) Σ_i ||a_i - b_σ(i)||``

over bijections σ (an exact optimal assignment, solved with
``scipy.optimize.linear_sum_assignment`` on the dense Euclidean cost matrix): the
mean matched *Euclidean* (not squared) distance. :func:`emd` returns it raw,
:func:`emd_x1000` returns ``1000 · EMD``, the reported number (2048 points per set).

The value depends on N even for identical shapes (sampling noise shrinks as N grows),
so only compare EMDs computed with the same N. Cost is O(N²) memory and roughly
O(N³) time: 2048 points take ~0.5 s.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

from splice_core.errors import InvalidValueError
from splice_neural.metrics._common import REPORT_SCALE, as_points

#: Points per set used by the protocol.
EMD_POINTS = 2048


def subsample(points: np.ndarray, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """Deterministic subset of ``n_points`` distinct rows (order kept) if there are more.

    Args:
        points: (N, 3) float. n_points: target size, <= N. rng: drawn from only if N > n.
    Returns:
        (n_points, 3) float64; ``points`` itself (as float64) when N == n_points.
    """
    p = as_points(points)
    if p.shape[0] < n_points:
        raise InvalidValueError(f"need at least {n_points} points, got {p.shape[0]}")
    if p.shape[0] == n_points:
        return p
    idx = np.sort(rng.choice(p.shape[0], size=n_points, replace=False))
    return p[idx]


def emd(a: np.ndarray, b: np.ndarray, n_points: int | None = EMD_POINTS, seed: int = 0) -> float:
    """Raw EMD: mean Euclidean distance under the optimal one-to-one matching.

    Args:
        a: (N, 3) float. b: (M, 3) float.
        n_points: size of both sets. Each set larger than this is subsampled to it
            without replacement with ``numpy.random.default_rng(seed)`` (``a`` first,
            then ``b`` from the same generator); a set smaller than it is an error.
            ``None`` uses the sets as given, which then must have equal size.
        seed: seed of the subsampling generator.
    Returns:
        float >= 0, in the units of the input coordinates.
    """
    pa, pb = as_points(a, "a"), as_points(b, "b")
    if n_points is None:
        if pa.shape[0] != pb.shape[0]:
            raise InvalidValueError(f"EMD needs equal-size sets, got {pa.shape[0]} and {pb.shape[0]}")
    else:
        rng = np.random.default_rng(seed)
        pa = subsample(pa, n_points, rng)
        pb = subsample(pb, n_points, rng)
    cost = cdist(pa, pb)
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].mean())


def emd_x1000(a: np.ndarray, b: np.ndarray, n_points: int | None = EMD_POINTS, seed: int = 0) -> float:
    """Reported EMD: ``1000 × emd(a, b, n_points, seed)``."""
    return REPORT_SCALE * emd(a, b, n_points, seed)
