"""Decoding shapes for an evaluation: mesh + occupancy per shape, memoised by content,
and how many pieces a decoded mesh falls into.

One decode per distinct shape serves every metric (IoU on the corner grid, surface
samples, fragments, the picture). :class:`ShapeDecoder` keys its memo by the values
that reach the decoder (validity, ``z``, ``g``), so a seeded diffusion call repeated for
the picture gives bit-identical shapes and costs no second decode.
"""

from __future__ import annotations

import hashlib
from typing import Any

import attrs
import numpy as np

from splice_core.shape import PartShape
from splice_neural.meshing.fragments import mesh_fragments

__all__ = [
    "Decoded",
    "MemoisedCheck",
    "ShapeDecoder",
    "decode_mesh_grid",
    "decode_shape",
    "mesh_fragments",
    "shape_key",
]


@attrs.frozen(eq=False)
class Decoded:
    """One decoded shape.

    Attributes:
        mesh: ``trimesh.Trimesh`` (vertices (V, 3), faces (F, 3); no faces for an empty shape).
        occupied: (R+1, R+1, R+1) bool occupancy at the decoding grid's corners.
        face_part: (F,) int64 index into ``shape.parts`` of each face's part, or None.
    """

    mesh: Any
    occupied: np.ndarray
    face_part: np.ndarray | None


def decode_mesh_grid(backend: Any, shape: PartShape, resolution: int) -> tuple[Any, np.ndarray]:
    """Mesh a shape coarse-to-fine and return ``(mesh, occupied)``; ``occupied`` is the
    (R+1)³ bool corner grid the mesh was extracted from (the grid IoU is measured on)."""
    decoded = decode_shape(backend, shape, resolution)
    return decoded.mesh, decoded.occupied


def decode_shape(backend: Any, shape: PartShape, resolution: int) -> Decoded:
    """:class:`Decoded` of ``shape``; a shape with no valid part gives an empty mesh."""
    import trimesh

    from splice_neural.decoding import decode_mesh

    if shape.n_valid == 0:
        empty = np.zeros((resolution + 1,) * 3, dtype=bool)
        return Decoded(trimesh.Trimesh(), empty, np.zeros(0, np.int64))
    result = decode_mesh(shape, backend, resolution=resolution)
    return Decoded(result.mesh, result.grid.volume > 0, result.face_part)


def shape_key(shape: PartShape) -> str:
    """Digest of everything a decoder sees: each part's validity, ``z`` and ``g``."""
    digest = hashlib.sha1()
    for part in shape.parts:
        digest.update(b"1" if part.valid else b"0")
        for array in (part.z, part.g.center, part.g.radii, part.g.rotation):
            digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


class ShapeDecoder:
    """Decodes shapes with one backend at one resolution, each distinct shape once.

    Args:
        backend: a decoder backend (``splice_neural.decoding.make_backend``).
        resolution: meshing grid, cells per axis.
    """

    def __init__(self, backend: Any, resolution: int) -> None:
        self.backend = backend
        self.resolution = int(resolution)
        self._memo: dict[str, Decoded] = {}

    def __call__(self, shape: PartShape) -> Decoded:
        key = shape_key(shape)
        if key not in self._memo:
            self._memo[key] = decode_shape(self.backend, shape, self.resolution)
        return self._memo[key]

    @property
    def decodes(self) -> int:
        """Distinct shapes decoded so far."""
        return len(self._memo)


class MemoisedCheck:
    """A shape check (``check(shape) -> bool``, e.g. generation's well-formedness check)
    asked once per distinct shape, keyed like :class:`ShapeDecoder`: the picture repeats
    the measurements' seeded generation, and its checks then cost nothing."""

    def __init__(self, check: Any) -> None:
        self.check = check
        self._memo: dict[str, bool] = {}

    def __call__(self, shape: PartShape) -> bool:
        key = shape_key(shape)
        if key not in self._memo:
            self._memo[key] = bool(self.check(shape))
        return self._memo[key]
