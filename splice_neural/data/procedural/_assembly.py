"""Turn labelled parts into a normalised :class:`SegmentedMesh`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from splice_neural.data.procedural._mesh import Piece
from splice_neural.data.segmented_mesh import SegmentedMesh


class MeshPart(NamedTuple):
    """One semantic part: a label and the closed pieces whose union is the part.

    Pieces of one part may overlap (e.g. an arm rest and its support post); each piece
    is closed on its own, so "inside the part" means inside any of its pieces.
    """

    label: str
    pieces: tuple[Piece, ...]


def part(label: str, *pieces: Piece) -> MeshPart:
    """Shorthand for ``MeshPart(label, pieces)``."""
    return MeshPart(label, tuple(pieces))


def normalise(vertices: np.ndarray) -> np.ndarray:
    """Centre (V, 3) vertices at their bbox centre and scale the longest side to 1."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    return (vertices - (lo + hi) / 2.0) / float((hi - lo).max())


def assemble(parts: Sequence[MeshPart], category: str, source: str) -> SegmentedMesh:
    """Concatenate parts into one mesh in the canonical frame.

    Args:
        parts: labelled parts in design units (y up, front +z).
        category: e.g. ``"chair"``.
        source: provenance string, e.g. ``"procedural:chair:17"``.

    Returns:
        A :class:`SegmentedMesh` centred at its bbox centre with longest side 1.0;
        ``face_part[f]`` is the index of ``f``'s part in ``parts``.
    """
    vertices, faces, face_part = [], [], []
    offset = 0
    for index, p in enumerate(parts):
        for piece in p.pieces:
            vertices.append(piece.vertices)
            faces.append(piece.faces + offset)
            face_part.append(np.full(len(piece.faces), index, dtype=np.int64))
            offset += len(piece.vertices)
    return SegmentedMesh(
        vertices=normalise(np.concatenate(vertices)),
        faces=np.concatenate(faces),
        face_part=np.concatenate(face_part),
        part_labels=tuple(p.label for p in parts),
        category=category,
        source=source,
    )
