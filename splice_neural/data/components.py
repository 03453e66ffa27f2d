"""Parts from connected components: split parts into their pieces, or segment a whole mesh.

A *piece* is a set of faces connected through shared vertices. Exporters often
duplicate vertices along seams (one copy per normal or UV), so vertices closer than
:data:`WELD_TOLERANCE` times the mesh's bounding-box diagonal count as shared; the mesh
itself is not changed.

Pieces with less than ``min_fraction`` (default :data:`MIN_PIECE_FRACTION`, 2 %) of
their part's surface area (screws, caps, stray triangles) are not parts of their own:
each is merged into the nearest kept piece of the same part (smallest vertex-to-vertex
distance). The largest piece is always kept, so a part of many equal slivers stays one
part. Pieces keep their part's label and raw name and appear in the order of their
first face.
"""

from __future__ import annotations

import numpy as np

from splice_core.errors import InvalidValueError
from splice_neural.data.segmented_mesh import SegmentedMesh

#: Pieces below this share of their part's area are merged into their nearest neighbour.
MIN_PIECE_FRACTION = 0.02
#: Vertices closer than this times the bounding-box diagonal count as one.
WELD_TOLERANCE = 1e-6
#: Label of the parts :func:`segment_components` makes; raw names are ``component_<k>``.
COMPONENT_LABEL = "component"


def check_min_fraction(value: float) -> float:
    """``value`` as a float in [0, 1), or :class:`InvalidValueError`."""
    number = float(value)
    if not 0.0 <= number < 1.0:
        raise InvalidValueError(f"min piece fraction: expected a number in [0, 1), got {value!r}")
    return number


def face_pieces(vertices: np.ndarray, faces: np.ndarray, tolerance: float) -> np.ndarray:
    """Connected pieces of a triangle set.

    Args:
        vertices: (V, 3) float64.
        faces: (F, 3) int64 indices into ``vertices``.
        tolerance: vertices closer than this (world units) are connected.
    Returns:
        (F,) int64 piece id of each face, numbered ``0 ..`` in order of first face.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    used, local = np.unique(faces, return_inverse=True)
    local = local.reshape(faces.shape)
    edges = [local[:, [0, 1]], local[:, [1, 2]]]
    if tolerance > 0:
        edges.append(cKDTree(vertices[used]).query_pairs(tolerance, output_type="ndarray").reshape(-1, 2))
    pairs = np.concatenate(edges).astype(np.int64)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(used), len(used)))
    _, vertex_piece = connected_components(graph, directed=False)
    return _by_first_face(vertex_piece[local[:, 0]])


def merge_small_pieces(
    vertices: np.ndarray, faces: np.ndarray, piece: np.ndarray, areas: np.ndarray, min_fraction: float
) -> np.ndarray:
    """Merge pieces below ``min_fraction`` of the total area into their nearest kept piece.

    Args:
        vertices: (V, 3); faces: (F, 3); piece: (F,) ids from :func:`face_pieces`;
        areas: (F,) triangle areas.
    Returns:
        (F,) int64 piece ids after merging, renumbered ``0 ..`` in order of first face.
    """
    from scipy.spatial import cKDTree

    n = int(piece.max()) + 1
    piece_area = np.bincount(piece, weights=areas, minlength=n)
    keep = piece_area >= min_fraction * piece_area.sum()
    keep[int(np.argmax(piece_area))] = True
    if keep.all():
        return piece
    kept_faces = keep[piece]
    kept_vertices = faces[kept_faces].reshape(-1)
    kept_owner = np.repeat(piece[kept_faces], 3)
    tree = cKDTree(vertices[kept_vertices])
    target = np.arange(n)
    for small in np.flatnonzero(~keep):
        corners = faces[piece == small].reshape(-1)
        distance, nearest = tree.query(vertices[corners])
        target[small] = kept_owner[nearest[int(np.argmin(distance))]]
    return _by_first_face(target[piece])


def _by_first_face(ids: np.ndarray) -> np.ndarray:
    """(F,) ids renumbered ``0 ..`` in the order their first face appears."""
    unique, first = np.unique(ids, return_index=True)
    rank = np.empty(int(ids.max()) + 1, dtype=np.int64)
    rank[unique[np.argsort(first)]] = np.arange(len(unique))
    return rank[ids]


def split_components(mesh: SegmentedMesh, min_fraction: float = MIN_PIECE_FRACTION) -> SegmentedMesh:
    """Each part split into its connected pieces (small pieces merged, see the module doc).

    Returns:
        A mesh with the same vertices and faces, more parts: every piece carries its
        part's label and raw name. Parts of one piece are unchanged.
    """
    min_fraction = check_min_fraction(min_fraction)
    tolerance = WELD_TOLERANCE * float(np.linalg.norm(np.ptp(mesh.bounds(), axis=0)))
    areas = mesh.face_areas()
    face_part = np.empty(len(mesh.faces), dtype=np.int64)
    labels: list[str] = []
    names: list[str] = []
    for part in range(mesh.n_parts):
        owned = np.flatnonzero(mesh.face_part == part)
        faces = mesh.faces[owned]
        piece = face_pieces(mesh.vertices, faces, tolerance)
        if piece.max() > 0:
            piece = merge_small_pieces(mesh.vertices, faces, piece, areas[owned], min_fraction)
        face_part[owned] = piece + len(labels)
        count = int(piece.max()) + 1
        labels.extend([mesh.part_labels[part]] * count)
        if mesh.part_names:
            names.extend([mesh.part_names[part]] * count)
    return SegmentedMesh(
        vertices=mesh.vertices,
        faces=mesh.faces,
        face_part=face_part,
        part_labels=labels,
        category=mesh.category,
        source=mesh.source,
        part_names=names,
    )


def segment_components(mesh: SegmentedMesh, min_fraction: float = MIN_PIECE_FRACTION) -> SegmentedMesh:
    """The whole mesh, whatever its parts, segmented into its connected pieces.

    Pieces below ``min_fraction`` of the total area merge into their nearest neighbour.
    Every part is labelled :data:`COMPONENT_LABEL` with raw name ``component_<k>``.
    """
    whole = SegmentedMesh(
        vertices=mesh.vertices,
        faces=mesh.faces,
        face_part=np.zeros(len(mesh.faces), dtype=np.int64),
        part_labels=[COMPONENT_LABEL],
        category=mesh.category,
        source=mesh.source,
    )
    pieces = split_components(whole, min_fraction)
    return SegmentedMesh(
        vertices=pieces.vertices,
        faces=pieces.faces,
        face_part=pieces.face_part,
        part_labels=pieces.part_labels,
        category=pieces.category,
        source=pieces.source,
        part_names=[f"{COMPONENT_LABEL}_{k}" for k in range(pieces.n_parts)],
    )
