"""Topology helpers for soups: welding, closedness, per-component orientation."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


def weld(vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(F, 3) int64 faces re-indexed so vertices closer than ~``tol`` share an index."""
    keys = np.round(np.asarray(vertices, np.float64) / tol).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    return inverse.reshape(-1)[np.asarray(faces, dtype=np.int64)]


def is_closed(vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-6) -> bool:
    """True when, after welding, every edge is shared by exactly two faces traversing it
    in opposite directions (a closed, consistently oriented 2-manifold-ish surface)."""
    f = weld(vertices, faces, tol)
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    if len(f) == 0:
        return False
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    n = int(f.max()) + 1
    forward = directed[:, 0] * n + directed[:, 1]
    backward = directed[:, 1] * n + directed[:, 0]
    f_sorted = np.sort(forward)
    if np.any(f_sorted[1:] == f_sorted[:-1]):
        return False  # an edge traversed twice in the same direction
    return bool(np.all(np.isin(backward, f_sorted, assume_unique=False)))


def component_labels(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F,) int64 connected-component id of each face (faces sharing a vertex connect)."""
    faces = np.asarray(faces, dtype=np.int64)
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    graph = coo_matrix(
        (np.ones(len(edges), dtype=np.int8), (edges[:, 0], edges[:, 1])),
        shape=(n_vertices, n_vertices),
    )
    _, labels = connected_components(graph, directed=False)
    return labels[faces[:, 0]].astype(np.int64)


def orient_outward(vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(F, 3) faces with each connected component flipped so its signed volume
    (measured about the component's centroid) is non-negative.

    CAD soups (PartNet) contain components modelled inside-out; the winding number of
    such a component is -1 inside and cancels other parts. Orientation *within* a
    component is left as it is.
    """
    vertices = np.asarray(vertices, np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    welded = weld(vertices, faces, tol)
    labels = component_labels(welded, int(welded.max()) + 1)
    tri = vertices[faces]
    n_comp = int(labels.max()) + 1
    counts = np.bincount(labels, minlength=n_comp)[:, None]
    centroid = np.stack([np.bincount(labels, tri[:, :, k].mean(1), n_comp) for k in range(3)], axis=1) / np.maximum(
        counts, 1
    )
    rel = tri - centroid[labels][:, None, :]
    volume = np.einsum("ij,ij->i", rel[:, 0], np.cross(rel[:, 1], rel[:, 2]))
    flip = np.bincount(labels, volume, n_comp) < 0
    out = faces.copy()
    sel = flip[labels]
    out[sel] = out[sel][:, ::-1]
    return out


def drop_duplicate_faces(vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(F', 3) faces keeping the first of every set of faces on the same three (welded)
    vertices, whatever their orientation.

    CAD soups often store two-sided surfaces as a face plus its reversed copy; their
    solid angles cancel, so the winding number of a closed two-sided box is 0 inside.
    """
    faces = np.asarray(faces, dtype=np.int64)
    key = np.sort(weld(vertices, faces, tol), axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    return faces[np.sort(first)]


def orient_consistently(vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(F, 3) faces with consistent winding inside every edge-connected patch, and every
    patch turned to positive signed volume (about its centroid).

    Two faces sharing a (welded) edge used by exactly those two faces are consistent
    when they traverse the edge in opposite directions; a breadth-first traversal of
    each patch flips faces to make every such pair consistent (a vectorised
    ``trimesh.repair.fix_winding``). Non-manifold edges do not connect faces.
    """
    from scipy.sparse.csgraph import breadth_first_order

    vertices = np.asarray(vertices, np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    n_faces = len(faces)
    if n_faces == 0:
        return faces.copy()
    welded = weld(vertices, faces, tol)
    directed = np.concatenate([welded[:, [0, 1]], welded[:, [1, 2]], welded[:, [2, 0]]])
    owner = np.tile(np.arange(n_faces), 3)
    key = np.sort(directed, axis=1)
    n = int(welded.max()) + 1
    flat_key = key[:, 0] * n + key[:, 1]
    order = np.argsort(flat_key, kind="stable")
    sorted_key = flat_key[order]
    starts = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
    counts = np.diff(np.r_[starts, len(sorted_key)])
    pair_start = starts[counts == 2]
    e1, e2 = order[pair_start], order[pair_start + 1]
    f1, f2 = owner[e1], owner[e2]
    keep = f1 != f2
    e1, e2, f1, f2 = e1[keep], e2[keep], f1[keep], f2[keep]
    # same direction along the shared edge -> inconsistent pair (weight 2), else 1
    weight = np.where(directed[e1, 0] == directed[e2, 0], 2, 1).astype(np.int8)
    graph = coo_matrix(
        (np.concatenate([weight, weight]), (np.concatenate([f1, f2]), np.concatenate([f2, f1]))),
        shape=(n_faces, n_faces),
    ).tocsr()
    n_comp, labels = connected_components(graph, directed=False)
    flip = np.zeros(n_faces, dtype=bool)
    first = np.unique(labels, return_index=True)[1]
    for root in first:
        bfs, pred = breadth_first_order(graph, int(root), directed=False)
        if len(bfs) < 2:
            continue
        nodes = bfs[1:]
        parents = pred[nodes]
        incons = np.asarray(graph[nodes, parents]).ravel() == 2
        flip_list = flip  # parents come earlier in BFS order: propagate sequentially
        for node, parent, bad in zip(nodes.tolist(), parents.tolist(), incons.tolist(), strict=True):
            flip_list[node] = flip_list[parent] ^ bad
    out = faces.copy()
    out[flip] = out[flip][:, ::-1]
    # outward: per patch, positive signed volume about the patch centroid
    tri = vertices[out]
    cnt = np.bincount(labels, minlength=n_comp)[:, None]
    centroid = np.stack([np.bincount(labels, tri[:, :, k].mean(1), n_comp) for k in range(3)], axis=1) / np.maximum(
        cnt, 1
    )
    rel = tri - centroid[labels][:, None, :]
    volume = np.einsum("ij,ij->i", rel[:, 0], np.cross(rel[:, 1], rel[:, 2]))
    inverted = (np.bincount(labels, volume, n_comp) < 0)[labels]
    out[inverted] = out[inverted][:, ::-1]
    return out
