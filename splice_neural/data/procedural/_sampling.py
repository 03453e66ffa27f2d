"""Small helpers for sampling shape parameters from a ``numpy.random.Generator``.

All helpers return plain Python values so parameter dataclasses compare and print
cleanly. Draw order is part of the reproducibility contract: changing the order in a
sampler changes every shape of that category.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from typing import TypeVar

import numpy as np

from splice_core.errors import InvalidValueError

T = TypeVar("T")

#: Thinnest allowed part dimension as a fraction of the shape's longest side: above one
#: voxel (1/64 = 0.0156) of a 64^3 grid over the unit cube.
MIN_THICKNESS = 0.025


def category_rng(category: str, seed: int) -> np.random.Generator:
    """Independent, platform-stable random stream for one (category, seed) pair.

    The stream is seeded with ``[crc32(category), seed]`` through ``SeedSequence``,
    so seed 5 of "chair" and seed 5 of "table" do not share draws.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidValueError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.default_rng([zlib.crc32(category.encode("utf-8")), int(seed)])


def uniform(rng: np.random.Generator, low: float, high: float) -> float:
    """A float drawn uniformly from ``[low, high)``."""
    return float(rng.uniform(low, high))


def thickness(rng: np.random.Generator, low: float, high: float, floor: float) -> float:
    """A uniform draw from ``[low, high)``, raised to at least ``floor``."""
    return max(float(rng.uniform(low, high)), floor)


def integer(rng: np.random.Generator, low: int, high: int) -> int:
    """An integer drawn uniformly from ``low .. high`` inclusive."""
    return int(rng.integers(low, high + 1))


def chance(rng: np.random.Generator, probability: float) -> bool:
    """True with the given probability."""
    return bool(rng.random() < probability)


def choice(rng: np.random.Generator, options: Sequence[T], weights: Sequence[float] | None = None) -> T:
    """One of ``options``, optionally weighted (weights need not sum to 1)."""
    if weights is None:
        return options[int(rng.integers(len(options)))]
    w = np.asarray(weights, dtype=np.float64)
    return options[int(rng.choice(len(options), p=w / w.sum()))]
