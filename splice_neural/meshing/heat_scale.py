"""The colour scale of attention heat maps: weight 0 -> dark purple, 1 -> yellow (viridis).

One absolute scale, never stretched to a picture's own range, so two pictures (before
and after an edit, or two parts) compare by colour. The browser editor draws its colour
bar from the same stops (the server sends them as hex colours).
"""

from __future__ import annotations

import numpy as np

#: (9, 3) uint8 RGB at weights 0, 1/8, ..., 1: matplotlib's viridis at those points.
HEAT_STOPS: np.ndarray = np.array(
    [
        (68, 1, 84),
        (71, 45, 123),
        (59, 82, 139),
        (44, 114, 142),
        (33, 145, 140),
        (40, 174, 128),
        (94, 201, 98),
        (173, 220, 48),
        (253, 231, 37),
    ],
    dtype=np.uint8,
)
HEAT_STOPS.setflags(write=False)


def heat_colors(values: np.ndarray) -> np.ndarray:
    """RGBA colours of weights on the scale (piecewise linear between the stops).

    Args:
        values: (N,) weights; clipped to [0, 1], NaN drawn as 0.
    Returns:
        (N, 4) uint8 RGBA, opaque.
    """
    t = np.clip(np.nan_to_num(np.asarray(values, dtype=np.float64).reshape(-1)), 0.0, 1.0)
    position = t * (len(HEAT_STOPS) - 1)
    low = np.minimum(position.astype(np.int64), len(HEAT_STOPS) - 2)
    frac = (position - low)[:, None]
    stops = HEAT_STOPS.astype(np.float64)
    rgb = stops[low] * (1.0 - frac) + stops[low + 1] * frac
    out = np.full((len(t), 4), 255, dtype=np.uint8)
    out[:, :3] = np.round(rgb).astype(np.uint8)
    return out


def heat_stops_hex() -> list[str]:
    """The stops as ``#rrggbb`` strings, weight 0 first (for CSS gradients)."""
    return ["#{:02x}{:02x}{:02x}".format(*(int(c) for c in stop)) for stop in HEAT_STOPS]
