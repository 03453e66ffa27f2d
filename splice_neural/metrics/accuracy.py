"""Mesh accuracy (docs/architecture.md, "Evaluation protocol").

``ACC(P, G) = percentile_90 { min_{g∈G} ||p - g|| : p ∈ P }``

the 90th percentile of the distances from each *output* (predicted) sample to its
nearest *ground-truth* sample. It is one-directional: it measures how far the output
strays from the ground truth, not whether it covers it. Percentiles use numpy's
default (linear interpolation between order statistics). :func:`accuracy` is raw,
:func:`accuracy_x1000` is the reported ``1000 · ACC``.

Distances are to ground-truth *samples*, not the exact surface, so even a perfect
output has a floor set by the ground-truth sampling density (see ``floors``).
"""

from __future__ import annotations

import numpy as np

from splice_core.errors import InvalidValueError
from splice_neural.metrics._common import REPORT_SCALE
from splice_neural.metrics.chamfer import nearest_distances

#: Percentile used by the protocol.
ACCURACY_PERCENTILE = 90.0


def accuracy(pred: np.ndarray, gt: np.ndarray, percentile: float = ACCURACY_PERCENTILE) -> float:
    """Raw accuracy: ``percentile``-th percentile of pred→gt nearest distances.

    Args:
        pred: (N, 3) float, output samples. gt: (M, 3) float, ground-truth samples.
        percentile: in [0, 100].
    Returns:
        float >= 0, in the units of the input coordinates.
    """
    if not 0.0 <= percentile <= 100.0:
        raise InvalidValueError(f"percentile must be in [0, 100], got {percentile}")
    return float(np.percentile(nearest_distances(pred, gt), percentile))


def accuracy_x1000(pred: np.ndarray, gt: np.ndarray, percentile: float = ACCURACY_PERCENTILE) -> float:
    """Reported accuracy: ``1000 × accuracy(pred, gt, percentile)``."""
    return REPORT_SCALE * accuracy(pred, gt, percentile)
