"""Parts drawn twice: near-identical Gaussians on top of each other.

A generated chair sometimes holds a cluster of back spindles standing on the seat, each
within a standard deviation of the next, that the decoder melts into one lump. Real
shapes rarely have even one such pair.

Two parts **coincide** when their radii, sorted, agree within :data:`SIZE_RATIO` on every
axis and each one's centre lies within :data:`SIGMAS` standard deviations of the other's
Gaussian (Mahalanobis distance in that part's own frame). Gaussians only, no decoding.

Measured with the shipped autoencoder and diffusion model (pairs per shape): of the 105
real shapes (84 train, 21 test), encoded, 3 have one coinciding pair and none has two; of
16 generated chairs (seed 0, first draws) 6 have two or more (up to 3), of 16 tables and 16
airplanes none. So the generation check refuses more than :data:`MAX_COINCIDENT_PAIRS`.
"""

from __future__ import annotations

import numpy as np

from splice_core.shape import PartShape

#: Each centre within this many standard deviations of the other part's Gaussian ...
SIGMAS = 1.0
#: ... and sorted radii within this factor of each other on every axis.
SIZE_RATIO = 1.5
#: A shape may hold this many coinciding pairs (real shapes: at most one).
MAX_COINCIDENT_PAIRS = 1


def _mahalanobis(shape: PartShape, index: int, point: np.ndarray) -> float:
    """Distance of ``point`` (3,) to part ``index``'s Gaussian, in its standard deviations."""
    g = shape.parts[index].g
    local = (np.asarray(g.rotation, np.float64).T @ (point - np.asarray(g.center, np.float64))) / np.asarray(
        g.radii, np.float64
    )
    return float(np.sqrt(local @ local))


def coincide(shape: PartShape, first: int, second: int) -> bool:
    """Whether parts ``first`` and ``second`` of ``shape`` coincide (see the module notes)."""
    a, b = shape.parts[first].g, shape.parts[second].g
    radii_a, radii_b = np.sort(np.asarray(a.radii, np.float64)), np.sort(np.asarray(b.radii, np.float64))
    if np.any(np.maximum(radii_a, radii_b) > SIZE_RATIO * np.minimum(radii_a, radii_b)):
        return False
    return (
        _mahalanobis(shape, first, np.asarray(b.center, np.float64)) < SIGMAS
        and _mahalanobis(shape, second, np.asarray(a.center, np.float64)) < SIGMAS
    )


def coincident_pairs(shape: PartShape) -> list[tuple[int, int]]:
    """Every coinciding ``(i, j)`` pair of valid part indices of ``shape``, ``i < j``."""
    valid = list(shape.valid_indices)
    return [(i, j) for k, i in enumerate(valid) for j in valid[k + 1 :] if coincide(shape, i, j)]
