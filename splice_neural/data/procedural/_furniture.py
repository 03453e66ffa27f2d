"""Leg and rod helpers shared by chairs, tables and lamps."""

from __future__ import annotations

import math

import numpy as np

from splice_neural.data.procedural import _mesh as m


def section(shape: str, size: float, sections: int = 16) -> np.ndarray:
    """(N, 2) outline of a ``"round"`` (diameter ``size``) or ``"square"`` cross-section."""
    if shape == "round":
        return m.circle_2d(size / 2.0, size / 2.0, sections)
    return m.rounded_rect_2d(size, size, 0.0)


def rod(shape: str, a: np.ndarray, b: np.ndarray, size: float) -> m.Piece:
    """Round (cylinder) or square (beam) rod of thickness ``size`` from ``a`` to ``b``."""
    return m.cylinder(a, b, size / 2.0) if shape == "round" else m.bar(a, b, size, size)


def leg(top: np.ndarray, bottom: np.ndarray, shape: str, size: float, taper: float) -> m.Piece:
    """A leg with flat horizontal ends from ``top`` (3,) down to ``bottom`` (3,).

    ``taper`` scales the bottom cross-section relative to the top one.
    """
    outline = section(shape, size)
    return m.horizontal_loft(np.stack([bottom, top]), [outline * taper, outline])


def splayed_legs(
    positions: list[tuple[float, float]],
    directions: list[tuple[float, float]],
    y_top: float,
    splay: float,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(top, bottom) centre points of legs that lean outward.

    Args:
        positions: ``(x, z)`` of each leg's top.
        directions: ``(dx, dz)`` outward direction of each leg's lean.
        y_top: height of the leg tops; bottoms are on the floor (y = 0).
        splay: lean angle in radians.
    """
    reach = y_top * math.tan(splay)
    return [
        (np.array([x, y_top, z]), np.array([x + dx * reach, 0.0, z + dz * reach]))
        for (x, z), (dx, dz) in zip(positions, directions, strict=True)
    ]


def point_at_height(top: np.ndarray, bottom: np.ndarray, y: float) -> np.ndarray:
    """(3,) point on the segment ``bottom -> top`` at height ``y``."""
    return bottom + (top - bottom) * ((y - bottom[1]) / (top[1] - bottom[1]))
