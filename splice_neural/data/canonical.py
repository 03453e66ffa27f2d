"""The canonical frame: y up, front +z, bbox centre at the origin, longest side 1.0.

After :func:`canonicalize` every vertex lies in ``[-0.5, 0.5]^3``. PartNet shapes are
already y-up / front +z; PSB shapes are rotated with :mod:`.psb_orientation`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from splice_core.errors import InvalidValueError
from splice_neural.data.errors import ShapeDataError
from splice_neural.data.segmented_mesh import SegmentedMesh


def canonical_matrix(mesh: SegmentedMesh, rotation: np.ndarray | None = None) -> np.ndarray:
    """(4, 4) similarity taking ``mesh`` coordinates to the canonical frame.

    ``x' = s * (R @ x - c)`` with ``R = rotation`` ((3, 3), new = R @ old; None =
    identity), ``c`` the bbox centre of the rotated mesh and ``s`` one over its longest
    side.
    """
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6):
        raise InvalidValueError(f"rotation must be an orthonormal (3, 3) matrix, got {rot}")
    used = mesh.vertices[np.unique(mesh.faces)] @ rot.T
    lo, hi = used.min(axis=0), used.max(axis=0)
    side = float(np.max(hi - lo))
    if not side > 0:
        raise ShapeDataError(f"{mesh.source}: degenerate mesh (zero-size bounding box)")
    matrix = np.eye(4)
    matrix[:3, :3] = rot / side
    matrix[:3, 3] = -(lo + hi) / 2 / side
    return matrix


def apply_matrix(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) affine matrix to (N, 3) points; returns (N, 3) float64."""
    points = np.asarray(points, dtype=np.float64)
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def normalize(mesh: SegmentedMesh) -> SegmentedMesh:
    """Centre the bbox on the origin and scale its longest side to 1.0 (no rotation)."""
    return canonicalize(mesh)


def canonicalize(mesh: SegmentedMesh, rotation: np.ndarray | None = None) -> SegmentedMesh:
    """Rotate by ``rotation`` ((3, 3), new = R @ old; None = identity), then centre the
    bbox and scale the longest side to 1.0."""
    return mesh.with_vertices(apply_matrix(mesh.vertices, canonical_matrix(mesh, rotation)))


def real_set_rotation(meta: dict[str, Any], path: str | Path = "") -> np.ndarray:
    """(3, 3) rotation into the canonical frame for a real-set file, from its ``meta``.

    PartNet (and anything without a known source) is already canonical: identity.
    PSB models use :data:`.psb_orientation.PSB_ORIENTATION`.
    """
    from splice_neural.data.psb_orientation import psb_rotation

    if str(meta.get("source", "")).lower() != "psb":
        return np.eye(3)
    try:
        return psb_rotation(int(meta["orig_id"]))
    except (KeyError, ValueError):
        raise ShapeDataError(
            f"{path}: PSB model {meta.get('orig_id')!r} has no entry in the orientation table"
        ) from None


def load_canonical(path: str | Path) -> SegmentedMesh:
    """:func:`~.load_any.load_segmented` followed by :func:`canonicalize`.

    Real-set ``.npz`` files get their orientation from their meta; every other format is
    assumed to be y-up / front +z already.
    """
    from splice_neural.data.load_any import load_segmented

    return canonicalize(load_segmented(path), file_rotation(path))


def file_rotation(path: str | Path) -> np.ndarray | None:
    """(3, 3) rotation into the canonical frame for the file at ``path``, or None (identity).

    Real-set ``.npz`` files name theirs in their meta; every other format is assumed to
    be y-up / front +z already.
    """
    path = Path(path)
    if path.suffix.lower() != ".npz":
        return None
    from splice_neural.data.load_npz import read_npz_meta

    return real_set_rotation(read_npz_meta(path), path)
