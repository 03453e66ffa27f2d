"""What ``splice import`` reads: a segmented mesh, optionally re-segmented, in the canonical frame."""

from __future__ import annotations

from pathlib import Path

from splice_core.errors import InvalidValueError
from splice_core.shape import MAX_PARTS
from splice_neural.data.canonical import canonicalize, file_rotation
from splice_neural.data.components import MIN_PIECE_FRACTION, segment_components, split_components
from splice_neural.data.errors import ShapeDataError
from splice_neural.data.load_any import load_segmented
from splice_neural.data.segmented_mesh import SegmentedMesh

#: ``--segment`` choices: how to find parts in a mesh whose file has none (or to ignore its own).
SEGMENT_COMPONENTS = "components"
SEGMENT_METHODS = (SEGMENT_COMPONENTS,)


def load_import_mesh(
    path: str | Path,
    *,
    segment: str | None = None,
    split: bool = False,
    min_piece_fraction: float = MIN_PIECE_FRACTION,
) -> SegmentedMesh:
    """Load any supported file (:func:`~.load_any.load_segmented`) for encoding.

    Args:
        segment: None keeps the file's parts; ``"components"`` discards them and makes
            each connected component of the whole mesh a part
            (:func:`~.components.segment_components`).
        split: split every part into its connected components
            (:func:`~.components.split_components`).
        min_piece_fraction: pieces below this share of their part's area merge into
            their nearest neighbour (both options).
    Returns:
        The mesh in the canonical frame (:func:`~.canonical.canonicalize`).
    Raises:
        ShapeDataError: what the loader rejects, or more parts than a shape may hold.
        InvalidValueError: an unknown ``segment`` or a fraction outside [0, 1).
    """
    if segment is not None and segment not in SEGMENT_METHODS:
        raise InvalidValueError(f"segment: expected one of {list(SEGMENT_METHODS)}, got {segment!r}")
    mesh = load_segmented(path)
    if segment == SEGMENT_COMPONENTS:
        mesh = segment_components(mesh, min_piece_fraction)
    if split:
        mesh = split_components(mesh, min_piece_fraction)
    if mesh.n_parts > MAX_PARTS:
        raise ShapeDataError(
            f"{path}: {mesh.n_parts} parts, more than the {MAX_PARTS} a shape may hold; "
            f"raise the smallest piece's share of its part (now {min_piece_fraction:g})"
        )
    return canonicalize(mesh, file_rotation(path))
