"""A vectorised z-buffer triangle rasterizer in NumPy (no GPU, no display, no GL).

Triangles are grouped by the size of their pixel bounding box (powers of two), and
each group is tested against its candidate pixels in one array operation, in chunks
that bound memory. Coverage is decided at pixel centres; depth is resolved on
``1 / depth``, which is exactly affine in screen space under perspective.
"""

from __future__ import annotations

import numpy as np

#: Upper bound on candidate (triangle, pixel) pairs held at once.
_CHUNK_PAIRS = 1 << 22


def _fragments(
    tri: np.ndarray, inv_depth: np.ndarray, lo: np.ndarray, hi: np.ndarray, side: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pixels covered by triangles whose bounding box fits ``side x side``.

    Args:
        tri: (n, 3, 2) float64 screen vertices.
        inv_depth: (n, 3) float64 reciprocal depths.
        lo, hi: (n, 2) int64 first and last pixel (x, y) of each clipped bounding box.
        side: bounding box side to scan.
    Returns:
        (k,) triangle row, (k,) x, (k,) y, (k,) interpolated 1/depth of covered pixels.
    """
    oy, ox = np.divmod(np.arange(side * side), side)
    px = lo[:, 0, None] + ox[None, :]
    py = lo[:, 1, None] + oy[None, :]
    cx, cy = px + 0.5, py + 0.5
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]

    def edge(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return (q[:, None, 0] - p[:, None, 0]) * (cy - p[:, None, 1]) - (q[:, None, 1] - p[:, None, 1]) * (
            cx - p[:, None, 0]
        )

    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    w0, w1, w2 = edge(b, c) / area[:, None], edge(c, a) / area[:, None], edge(a, b) / area[:, None]
    inside = (w0 >= 0) & (w1 >= 0) & (w2 >= 0) & (px <= hi[:, 0, None]) & (py <= hi[:, 1, None])
    row, col = np.nonzero(inside)
    inv = w0[row, col] * inv_depth[row, 0] + w1[row, col] * inv_depth[row, 1] + w2[row, col] * inv_depth[row, 2]
    return row, px[row, col], py[row, col], inv


def rasterize(xy: np.ndarray, depth: np.ndarray, faces: np.ndarray, width: int, height: int) -> np.ndarray:
    """Which face is visible at each pixel.

    Args:
        xy: (V, 2) float pixel coordinates of the vertices (x right, y down).
        depth: (V,) float distance in front of the camera; faces with a vertex at
            depth <= 0 are dropped.
        faces: (F, 3) int vertex indices.
        width, height: image size.
    Returns:
        (height, width) int64 face index per pixel, -1 where no face covers it.
    """
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    face_buf = np.full(width * height, -1, dtype=np.int64)
    inv_buf = np.zeros(width * height, dtype=np.float64)
    if len(faces) == 0:
        return face_buf.reshape(height, width)
    tri = np.asarray(xy, dtype=np.float64)[faces]
    z = np.asarray(depth, dtype=np.float64)[faces]
    lo = np.ceil(tri.min(axis=1) - 0.5).astype(np.int64)
    hi = np.floor(tri.max(axis=1) - 0.5).astype(np.int64)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [width - 1, height - 1])
    extent = hi - lo + 1
    area = (tri[:, 1, 0] - tri[:, 0, 0]) * (tri[:, 2, 1] - tri[:, 0, 1]) - (tri[:, 1, 1] - tri[:, 0, 1]) * (
        tri[:, 2, 0] - tri[:, 0, 0]
    )
    keep = np.all(z > 0, axis=1) & np.all(extent > 0, axis=1) & (np.abs(area) > 1e-12)
    ids = np.flatnonzero(keep)
    side = extent[ids].max(axis=1) if ids.size else np.zeros(0, dtype=np.int64)
    size_class = np.ceil(np.log2(np.maximum(side, 1))).astype(np.int64)
    for cls in np.unique(size_class):
        group = ids[size_class == cls]
        s = 1 << int(cls)
        per_chunk = max(1, _CHUNK_PAIRS // (s * s))
        for start in range(0, group.size, per_chunk):
            sel = group[start : start + per_chunk]
            row, px, py, inv = _fragments(tri[sel], 1.0 / z[sel], lo[sel], hi[sel], s)
            if row.size == 0:
                continue
            pix = py * width + px
            order = np.lexsort((-inv, pix))
            pix, inv, face = pix[order], inv[order], sel[row[order]]
            first = np.ones(pix.size, dtype=bool)
            first[1:] = pix[1:] != pix[:-1]
            pix, inv, face = pix[first], inv[first], face[first]
            nearer = inv > inv_buf[pix]
            inv_buf[pix[nearer]] = inv[nearer]
            face_buf[pix[nearer]] = face[nearer]
    return face_buf.reshape(height, width)
