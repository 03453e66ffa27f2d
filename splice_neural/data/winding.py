"""Generalized winding numbers of triangle soups (Jacobson et al. 2013).

``w(p) = 1/(4 pi) * sum_t solid_angle_t(p)``: 1 inside a closed, outward-oriented
surface, 0 outside, and a smooth, robust in-between value for open or self-intersecting
soups; ``w >= 0.5`` is "inside".

:func:`winding_numbers_exact` is the plain O(N * F) sum (chunked). :func:`winding_numbers`
is the fast version used on real meshes (Barill et al. 2018, "Fast winding numbers for
soups and clouds"): a bounding-volume tree over the triangles; a node farther from the
query than ``beta`` times its radius contributes its second-order multipole expansion,
nearer leaves are summed exactly. The traversal is vectorised over (query, node) pairs.
"""

from __future__ import annotations

import attrs
import numpy as np

_PAIR_BUDGET = 1 << 15  # query x triangle pairs per exact block (fits in cache)
_QUERY_CHUNK = 4096  # queries traversed together in the fast method


def solid_angles(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed solid angle of each triangle seen from each point (Van Oosterom-Strackee).

    Args:
        points: (N, 3) float64; triangles: (T, 3, 3) float64 corners.
    Returns:
        (N, T) float64 in (-2 pi, 2 pi); positive when the point lies behind the
        right-handed normal ``(b - a) x (c - a)``.
    """
    return _solid_angle_parts([triangles[None, :, c, k] - points[:, k : k + 1] for c in range(3) for k in range(3)])


def _solid_angle_parts(parts: list[np.ndarray]) -> np.ndarray:
    """Solid angles from corner-minus-point components [ax, ay, az, bx, ..., cz]."""
    ax, ay, az, bx, by, bz, cx, cy, cz = parts
    la = np.sqrt(ax * ax + ay * ay + az * az)
    lb = np.sqrt(bx * bx + by * by + bz * bz)
    lc = np.sqrt(cx * cx + cy * cy + cz * cz)
    numerator = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
    denominator = (
        la * lb * lc
        + (ax * bx + ay * by + az * bz) * lc
        + (bx * cx + by * cy + bz * cz) * la
        + (cx * ax + cy * ay + cz * az) * lb
    )
    return 2.0 * np.arctan2(numerator, denominator)


def winding_numbers_exact(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) float64 exact generalized winding number at each of (N, 3) ``points``."""
    triangles = np.asarray(vertices, np.float64)[np.asarray(faces, dtype=np.int64)]
    points = np.asarray(points, np.float64)
    out = np.zeros(len(points))
    if len(triangles) == 0:
        return out
    t_block = max(1, min(len(triangles), _PAIR_BUDGET // 64))
    n_block = max(1, _PAIR_BUDGET // t_block)
    for i in range(0, len(points), n_block):
        for j in range(0, len(triangles), t_block):
            omega = solid_angles(points[i : i + n_block], triangles[j : j + t_block])
            out[i : i + n_block] += omega.sum(axis=1)
    return out / (4.0 * np.pi)


@attrs.frozen(eq=False)
class WindingTree:
    """Bounding-volume tree with multipole moments, built by :func:`build_winding_tree`.

    Node arrays (K nodes): ``center`` (K,3) area-weighted centroid, ``radius`` (K,),
    ``normal`` (K,3) summed area vectors, ``moment`` (K,3,3) sum of
    ``(p_t - center) outer A_t``, ``children`` (K,2) int (-1 for leaves), ``leaf_row``
    (K,) int row of each leaf in ``leaf_corners`` (-1 for inner nodes), ``leaf_corners``
    (n_leaves, 9, L) float32 corner coordinates ``[ax, ay, az, bx, ..., cz]`` of each
    leaf's triangles, padded with degenerate (zero) triangles.
    """

    center: np.ndarray
    radius: np.ndarray
    normal: np.ndarray
    moment: np.ndarray
    children: np.ndarray
    leaf_row: np.ndarray
    leaf_corners: np.ndarray


def build_winding_tree(vertices: np.ndarray, faces: np.ndarray, leaf_size: int = 16) -> WindingTree:
    """Median-split tree over triangle centroids (longest axis first)."""
    tri = np.asarray(vertices, np.float64)[np.asarray(faces, dtype=np.int64)]
    n_tri = len(tri)
    area_vec = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(area_vec, axis=1)
    centroid = tri.mean(axis=1)

    order = np.arange(n_tri)
    ranges: list[tuple[int, int]] = []
    children: list[list[int]] = []
    stack = [(0, n_tri, -1, 0)]
    while stack:
        start, end, parent, slot = stack.pop()
        node = len(ranges)
        ranges.append((start, end))
        children.append([-1, -1])
        if parent >= 0:
            children[parent][slot] = node
        if end - start <= leaf_size:
            continue
        sub = order[start:end]
        c = centroid[sub]
        axis = int(np.argmax(c.max(0) - c.min(0)))
        mid = (end - start) // 2
        order[start:end] = sub[np.argpartition(c[:, axis], mid)]
        stack.append((start + mid, end, node, 1))
        stack.append((start, start + mid, node, 0))

    # moments per node from prefix sums over the reordered triangles
    a, av, p = area[order], area_vec[order], centroid[order]

    def cum(x: np.ndarray) -> np.ndarray:
        return np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])

    c_area, c_ap, c_av = cum(a), cum(a[:, None] * p), cum(av)
    c_pav = cum(p[:, :, None] * av[:, None, :])
    r = np.array(ranges)
    s, e = r[:, 0], r[:, 1]
    total_area = c_area[e] - c_area[s]
    mean_p = (c_ap[e] - c_ap[s]) / np.maximum(total_area, 1e-300)[:, None]
    plain_mean = np.array([p[i:j].mean(0) for i, j in ranges])
    center = np.where(total_area[:, None] > 0, mean_p, plain_mean)
    normal = c_av[e] - c_av[s]
    moment = (c_pav[e] - c_pav[s]) - center[:, :, None] * normal[:, None, :]
    corners = tri[order]
    radius = np.array([np.sqrt(((corners[i:j] - center[k]) ** 2).sum(-1).max()) for k, (i, j) in enumerate(ranges)])
    child = np.array(children, dtype=np.int64)
    leaves = np.flatnonzero(child[:, 0] < 0)
    leaf_row = np.full(len(ranges), -1, dtype=np.int64)
    leaf_row[leaves] = np.arange(len(leaves))
    leaf_corners = np.zeros((len(leaves), 9, leaf_size), dtype=np.float32)
    flat = tri.reshape(n_tri, 9)
    for row, k in enumerate(leaves):
        i, j = ranges[k]
        leaf_corners[row, :, : j - i] = flat[order[i:j]].T
    return WindingTree(center, radius, normal, moment, child, leaf_row, leaf_corners)


def winding_numbers(
    vertices: np.ndarray,
    faces: np.ndarray,
    points: np.ndarray,
    beta: float = 2.0,
    leaf_size: int = 16,
    tree: WindingTree | None = None,
) -> np.ndarray:
    """(N,) float64 generalized winding numbers, fast tree approximation.

    Args:
        vertices: (V, 3) float; faces: (F, 3) int; points: (N, 3) float.
        beta: a node counts as far beyond ``beta`` times its radius; larger is more
            exact and slower (beta=2: errors ~1e-3 of a full turn).
        tree: a prebuilt :class:`WindingTree` for these vertices/faces (optional).
    """
    points = np.asarray(points, np.float64)
    if len(faces) == 0 or len(points) == 0:
        return np.zeros(len(points))
    if tree is None:
        tree = build_winding_tree(vertices, faces, leaf_size)
    out = np.zeros(len(points))
    for i in range(0, len(points), _QUERY_CHUNK):
        out[i : i + _QUERY_CHUNK] = _traverse(tree, points[i : i + _QUERY_CHUNK], beta)
    return out


def _traverse(tree: WindingTree, q: np.ndarray, beta: float) -> np.ndarray:
    n = len(q)
    acc = np.zeros(n)
    # per-node data for the far test (centre, (beta r)^2) and the expansion (normal, moment)
    # (float32 halves the memory traffic of the gathers; sums stay float64)
    test = np.concatenate([tree.center, (beta * tree.radius[:, None]) ** 2], axis=1)
    test = test.astype(np.float32)
    expansion = np.concatenate([tree.normal, tree.moment.reshape(-1, 9)], axis=1)
    expansion = expansion.astype(np.float32)
    q32 = q.astype(np.float32)
    is_leaf = tree.children[:, 0] < 0
    pq = np.arange(n)
    pn = np.zeros(n, dtype=np.int64)
    while len(pq):
        node = test[pn]  # (M, 4)
        d = node[:, 0:3] - q32[pq]  # (M, 3) from query to node centre
        dist2 = np.einsum("mc,mc->m", d, d)
        far = dist2 > node[:, 3]
        if far.any():
            value = _multipole(expansion[pn[far]], d[far], dist2[far])
            acc += np.bincount(pq[far], value, n)
        near = ~far
        leaf = near & is_leaf[pn]
        if leaf.any():
            acc += np.bincount(pq[leaf], _leaf_exact(tree, pn[leaf], q[pq[leaf]]), n)
        inner = near & ~leaf
        pq = np.repeat(pq[inner], 2)
        pn = tree.children[pn[inner]].reshape(-1)
    return acc / (4.0 * np.pi)


def _multipole(node: np.ndarray, d: np.ndarray, dist2: np.ndarray) -> np.ndarray:
    """Second-order expansion of sum_t A_t . (p_t - q) / |p_t - q|^3 about node centres.

    ``node``: (M, 12) rows ``normal (3) | moment (9)``; ``d``: (M, 3) centre minus query.
    The Jacobian of f(p) = (p - q)/|p - q|^3 at the centre is I/r^3 - 3 d d^T / r^5.
    """
    inv_r3 = dist2**-1.5
    nx, ny, nz = node[:, 0], node[:, 1], node[:, 2]
    dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    first = nx * dx + ny * dy + nz * dz
    m = node[:, 3:12]
    trace = m[:, 0] + m[:, 4] + m[:, 8]
    md_x = m[:, 0] * dx + m[:, 1] * dy + m[:, 2] * dz
    md_y = m[:, 3] * dx + m[:, 4] * dy + m[:, 5] * dz
    md_z = m[:, 6] * dx + m[:, 7] * dy + m[:, 8] * dz
    ddm = dx * md_x + dy * md_y + dz * md_z
    return (first + trace - 3.0 * ddm / dist2) * inv_r3


def _leaf_exact(tree: WindingTree, nodes: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Exact solid-angle sum of each leaf's triangles seen from its paired query."""
    out = np.empty(len(nodes))
    width = tree.leaf_corners.shape[2]
    step = max(1, _PAIR_BUDGET // width)
    rows = tree.leaf_row[nodes]
    q32 = q.astype(np.float32)
    for i in range(0, len(nodes), step):
        corners = tree.leaf_corners[rows[i : i + step]]  # (m, 9, L)
        qq = q32[i : i + step]
        parts = [corners[:, j] - qq[:, j % 3, None] for j in range(9)]
        out[i : i + step] = _solid_angle_parts(parts).sum(axis=1, dtype=np.float64)
    return out
