"""Chamfer distance (docs/architecture.md, "Evaluation protocol").

``CD(A, B) = mean_{a∈A} min_{b∈B} ||a - b||² + mean_{b∈B} min_{a∈A} ||a - b||²``

i.e. the mean *squared* nearest-neighbour distance in each direction, the two
directions *summed* (not averaged). :func:`chamfer_distance` returns this raw value;
:func:`chamfer_distance_x1000` returns ``1000 · CD``, the number the protocol reports
(on shapes normalised to a unit largest bounding-box side, ~30k points each).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from splice_neural.metrics._common import REPORT_SCALE, as_points


def nearest_distances(query: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Euclidean distance from each query point to its nearest reference point.

    Args:
        query: (N, 3) float. reference: (M, 3) float.
    Returns:
        (N,) float64.
    """
    q = as_points(query, "query")
    r = as_points(reference, "reference")
    dist, _ = cKDTree(r).query(q)
    return np.asarray(dist, dtype=np.float64)


def chamfer_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Raw Chamfer distance (sum of the two mean squared NN distances), *not* scaled.

    Args:
        a: (N, 3) float. b: (M, 3) float. Sizes may differ.
    Returns:
        float >= 0, in squared units of the input coordinates.
    """
    d_ab = nearest_distances(a, b)
    d_ba = nearest_distances(b, a)
    return float(np.mean(d_ab**2) + np.mean(d_ba**2))


def chamfer_distance_x1000(a: np.ndarray, b: np.ndarray) -> float:
    """Reported Chamfer distance: ``1000 × chamfer_distance(a, b)``.

    Args:
        a: (N, 3) float. b: (M, 3) float.
    Returns:
        float >= 0.
    """
    return REPORT_SCALE * chamfer_distance(a, b)
