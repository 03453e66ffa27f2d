"""Closed, consistently oriented triangle-mesh primitives built from raw arrays.

Everything is made by one routine, :func:`loft`: a stack of ``K`` closed rings of
``N`` points each, joined by quads, with each end closed by a triangle fan (around
the ring's centroid, or around a given apex point for cones and pointed noses).
Boxes, cylinders, capsules, cones, tapered legs, airfoil wings and surfaces of
revolution are all lofts. Every piece has unique vertices, every edge is shared by
exactly two faces, and faces wind counter-clockwise seen from outside (positive
signed volume), so each piece is watertight on its own.

The primitives work in plain NumPy (no ``trimesh`` objects) because thousands of
shapes are generated per training run; ``tests/data/test_procedural.py`` checks them
against ``trimesh``'s ``is_watertight`` / ``is_winding_consistent``.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

_Y = np.array([0.0, 1.0, 0.0])


class Piece(NamedTuple):
    """One closed mesh component.

    Attributes:
        vertices: (V, 3) float64 positions.
        faces: (F, 3) int64 vertex indices, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    faces: np.ndarray


def loft(
    rings: np.ndarray,
    start_apex: np.ndarray | None = None,
    end_apex: np.ndarray | None = None,
) -> Piece:
    """Join a stack of closed rings into one closed mesh.

    Args:
        rings: (K, N, 3) points; ring ``k`` point ``i`` connects to ring ``k+1`` point
            ``i``. All rings must wind the same way; each must be star-shaped around its
            centroid (end caps are triangle fans). ``K >= 1``, ``N >= 3``.
        start_apex: (3,) apex of the fan closing ring 0 (default: its centroid).
        end_apex: (3,) apex of the fan closing ring ``K-1`` (default: its centroid).

    Returns:
        A :class:`Piece` with ``K*N + 2`` vertices and ``2*N*K`` faces, oriented
        outward.
    """
    rings = np.asarray(rings, dtype=np.float64)
    n_rings, n_points, _ = rings.shape
    start = rings[0].mean(axis=0) if start_apex is None else np.asarray(start_apex, float)
    end = rings[-1].mean(axis=0) if end_apex is None else np.asarray(end_apex, float)
    vertices = np.concatenate([rings.reshape(-1, 3), start[None], end[None]])
    faces = _loft_faces(n_rings, n_points)
    if signed_volume(vertices, faces) < 0:
        faces = faces[:, ::-1]
    return Piece(vertices, faces.copy())


@functools.lru_cache(maxsize=256)
def _loft_faces(n_rings: int, n_points: int) -> np.ndarray:
    """(2 * n_points * n_rings, 3) read-only face topology of :func:`loft`."""
    index = np.arange(n_rings * n_points).reshape(n_rings, n_points)
    nxt = np.roll(index, -1, axis=1)
    a, a1, b, b1 = index[:-1], nxt[:-1], index[1:], nxt[1:]
    sides = np.concatenate(
        [
            np.stack([a, a1, b1], axis=-1).reshape(-1, 3),
            np.stack([a, b1, b], axis=-1).reshape(-1, 3),
        ]
    )
    c0 = np.full(n_points, n_rings * n_points)
    cap0 = np.stack([c0, nxt[0], index[0]], axis=-1)
    cap1 = np.stack([c0 + 1, index[-1], nxt[-1]], axis=-1)
    faces = np.concatenate([sides, cap0, cap1]).astype(np.int64)
    faces.flags.writeable = False
    return faces


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed mesh; positive when faces wind outward.

    Args:
        vertices: (V, 3); faces: (F, 3).
    """
    return float(np.linalg.det(vertices[faces]).sum() / 6.0)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two (3,) vectors (``np.cross`` is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def perpendicular_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``u, v`` with ``u x v`` along ``axis``.

    Args:
        axis: (3,) non-zero direction.

    Returns:
        ``(u, v)``, each (3,).
    """
    w = np.asarray(axis, dtype=np.float64)
    w = w / np.linalg.norm(w)
    helper = np.array([1.0, 0.0, 0.0]) if abs(w[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = cross(helper, w)
    u /= np.linalg.norm(u)
    v = cross(w, u)
    return u, v


def circle_2d(radius_a: float, radius_b: float, sections: int, phase: float = 0.0) -> np.ndarray:
    """(sections, 2) counter-clockwise points on an axis-aligned ellipse."""
    t = phase + np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    return np.stack([radius_a * np.cos(t), radius_b * np.sin(t)], axis=-1)


def rounded_rect_2d(width: float, depth: float, corner: float, corner_points: int = 5) -> np.ndarray:
    """(M, 2) counter-clockwise outline of a rectangle with rounded corners.

    Args:
        width, depth: full side lengths.
        corner: corner radius, clipped to ``[0, min(width, depth) / 2)``; ``<= 1e-4``
            gives a sharp 4-point rectangle.
        corner_points: points per quarter circle.
    """
    hw, hd = width / 2.0, depth / 2.0
    corner = min(corner, 0.499 * min(width, depth))
    if corner <= 1e-4:
        return np.array([[-hw, -hd], [hw, -hd], [hw, hd], [-hw, hd]])
    out = []
    centres = [
        (hw - corner, -hd + corner),
        (hw - corner, hd - corner),
        (-hw + corner, hd - corner),
        (-hw + corner, -hd + corner),
    ]
    for k, (cx, cy) in enumerate(centres):
        t = np.linspace(-np.pi / 2 + k * np.pi / 2, k * np.pi / 2, corner_points)
        out.append(np.stack([cx + corner * np.cos(t), cy + corner * np.sin(t)], axis=-1))
    return np.concatenate(out)


def horizontal_loft(centres: np.ndarray, outlines: list[np.ndarray] | np.ndarray) -> Piece:
    """Loft horizontal cross-sections (in the x-z plane) placed at given centres.

    Caps are horizontal, so a leg built this way stands flat on the floor and meets a
    seat flat even when it is splayed.

    Args:
        centres: (K, 3) centre of each section.
        outlines: K arrays of (N, 2) ``(x, z)`` offsets, or one (K, N, 2) array.
    """
    centres = np.asarray(centres, dtype=np.float64)
    outlines = np.asarray(outlines, dtype=np.float64)
    rings = np.empty(outlines.shape[:2] + (3,))
    rings[..., 0] = centres[:, None, 0] + outlines[..., 0]
    rings[..., 1] = centres[:, None, 1]
    rings[..., 2] = centres[:, None, 2] + outlines[..., 1]
    return loft(rings)


def box(center: np.ndarray, size: np.ndarray, rotation: np.ndarray | None = None) -> Piece:
    """Box of full side lengths ``size`` (3,), centred at ``center`` (3,).

    ``rotation`` (3, 3) maps box-local axes to world axes (columns), default identity.
    """
    sx, sy, sz = np.asarray(size, dtype=np.float64) / 2.0
    rect = np.array([[-sx, -sz], [sx, -sz], [sx, sz], [-sx, sz]])
    local = np.zeros((2, 4, 3))
    local[:, :, 0] = rect[:, 0]
    local[:, :, 2] = rect[:, 1]
    local[0, :, 1], local[1, :, 1] = -sy, sy
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    return loft(local @ rot.T + np.asarray(center, dtype=np.float64))


def bar(p0: np.ndarray, p1: np.ndarray, width: float, height: float) -> Piece:
    """Rectangular beam from ``p0`` to ``p1`` (each (3,)).

    ``height`` is measured along the direction closest to world up, ``width`` across.
    """
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    side = cross(_Y, axis)
    if np.linalg.norm(side) < 1e-6:  # vertical beam
        side = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    up = cross(axis, side)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    offsets = corners[:, :1] * side * width / 2 + corners[:, 1:] * up * height / 2
    return loft(np.stack([p0 + offsets, p1 + offsets]))


def cylinder(p0: np.ndarray, p1: np.ndarray, radius: float, sections: int = 16) -> Piece:
    """Cylinder with flat caps from ``p0`` to ``p1`` (each (3,))."""
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    u, v = perpendicular_basis(p1 - p0)
    circle = circle_2d(radius, radius, sections)
    offsets = circle[:, :1] * u + circle[:, 1:] * v
    return loft(np.stack([p0 + offsets, p1 + offsets]))


def lathe(
    origin: np.ndarray,
    axis: np.ndarray,
    stations: np.ndarray,
    radii: np.ndarray,
    sections: int = 16,
    start_apex: float | None = None,
    end_apex: float | None = None,
    lateral: np.ndarray | None = None,
    squash: float = 1.0,
) -> Piece:
    """Surface of revolution around ``axis`` (a loft of circles).

    Args:
        origin: (3,) point on the axis at station 0.
        axis: (3,) axis direction (normalised here).
        stations: (K,) positions of the rings along the axis, increasing.
        radii: (K,) ring radii (> 0).
        sections: points per ring.
        start_apex, end_apex: axis positions of the apexes that close the first and
            last ring (``None``: flat cap).
        lateral: (K, 3) optional offset of each ring centre (e.g. an upswept tail).
        squash: ratio of the ring's ``v`` radius to its ``u`` radius (elliptic rings).
    """
    origin = np.asarray(origin, dtype=np.float64)
    w = np.asarray(axis, dtype=np.float64)
    w = w / np.linalg.norm(w)
    u, v = perpendicular_basis(w)
    stations = np.asarray(stations, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    shift = np.zeros((len(stations), 3)) if lateral is None else np.asarray(lateral, float)
    circle = circle_2d(1.0, squash, sections)
    centres = origin + stations[:, None] * w + shift
    rings = centres[:, None, :] + radii[:, None, None] * (circle[None, :, :1] * u + circle[None, :, 1:] * v)
    apex0 = None if start_apex is None else origin + start_apex * w + shift[0]
    apex1 = None if end_apex is None else origin + end_apex * w + shift[-1]
    return loft(rings, apex0, apex1)


def capsule(p0: np.ndarray, p1: np.ndarray, radius: float, sections: int = 16) -> Piece:
    """Capsule (cylinder with hemispherical ends) whose axis runs ``p0`` to ``p1``."""
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    length = float(np.linalg.norm(p1 - p0))
    axis = (p1 - p0) / length if length > 1e-9 else _Y
    angles = np.linspace(-np.pi / 2, 0.0, 4)[1:]  # three rings per hemisphere
    top = angles[::-1] if length > 1e-9 else angles[-2::-1]  # a sphere shares its equator
    stations = np.concatenate([radius * np.sin(angles), length - radius * np.sin(top)])
    radii = np.concatenate([radius * np.cos(angles), radius * np.cos(top)])
    return lathe(p0, axis, stations, radii, sections, -radius, length + radius)


def sphere(center: np.ndarray, radius: float, sections: int = 12) -> Piece:
    """Low-poly sphere (a capsule of zero length)."""
    c = np.asarray(center, dtype=np.float64)
    return capsule(c, c, radius, sections)


def cone(base: np.ndarray, apex: np.ndarray, radius: float, sections: int = 16) -> Piece:
    """Cone with a flat base disc of ``radius`` at ``base`` (3,) and tip at ``apex`` (3,)."""
    base, apex = np.asarray(base, dtype=np.float64), np.asarray(apex, dtype=np.float64)
    u, v = perpendicular_basis(apex - base)
    circle = circle_2d(radius, radius, sections)
    ring = base + circle[:, :1] * u + circle[:, 1:] * v
    return loft(ring[None], None, apex)


def transform(piece: Piece, rotation: np.ndarray, translation: np.ndarray) -> Piece:
    """Rigidly move a piece: ``x -> rotation @ x + translation`` (rotation (3,3), det +1)."""
    return Piece(piece.vertices @ np.asarray(rotation).T + np.asarray(translation), piece.faces)


def mirror_x(piece: Piece) -> Piece:
    """Mirror a piece through the plane x = 0, keeping faces outward."""
    return Piece(piece.vertices * np.array([-1.0, 1.0, 1.0]), piece.faces[:, ::-1].copy())


def rotation_x(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about +x (right-handed)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
