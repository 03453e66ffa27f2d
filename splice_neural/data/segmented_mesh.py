"""The one in-memory type every loader and the procedural generator produce."""

from __future__ import annotations

import attrs
import numpy as np

from splice_neural.data.errors import ShapeDataError


def _as_vertices(value: object) -> np.ndarray:
    return np.asarray(value, dtype=np.float64)


def _as_index(value: object) -> np.ndarray:
    array = np.asarray(value)
    if array.size and not np.issubdtype(array.dtype, np.integer):
        rounded = np.rint(array)
        if not np.array_equal(rounded, array):
            raise ShapeDataError(f"index array must hold integers, got dtype {array.dtype}")
        array = rounded
    return array.astype(np.int64)


@attrs.frozen(eq=False)
class SegmentedMesh:
    """A triangle mesh whose faces are grouped into parts.

    Attributes:
        vertices: (V, 3) float64 vertex positions.
        faces: (F, 3) int64 vertex indices, 0-based.
        face_part: (F,) int64 part id of each face, in ``0 .. n_parts - 1``; every part
            owns at least one face.
        part_labels: one semantic label per part (e.g. ``"leg"``; ``"segment_3"`` where the
            source has no names). ``len(part_labels) == n_parts``.
        category: e.g. ``"chair"``.
        source: where the shape came from (file path, ``"procedural:chair:17"``, ...).
        part_names: the raw name of each part as its file wrote it (``"Leg.001"``) where
            the label was normalised from one, else empty. ``len`` is 0 or ``n_parts``.

    Construction validates everything and raises :class:`ShapeDataError` (a
    ``ValueError``) whose message starts with ``source``.
    """

    vertices: np.ndarray = attrs.field(converter=_as_vertices)
    faces: np.ndarray = attrs.field(converter=_as_index)
    face_part: np.ndarray = attrs.field(converter=_as_index)
    part_labels: tuple[str, ...] = attrs.field(converter=lambda v: tuple(str(s) for s in v))
    category: str = "unknown"
    source: str = ""
    part_names: tuple[str, ...] = attrs.field(default=(), converter=lambda v: tuple(str(s) for s in v))

    def __attrs_post_init__(self) -> None:
        at = f"{self.source}: " if self.source else ""
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3:
            raise ShapeDataError(f"{at}vertices must be (V, 3), got {self.vertices.shape}")
        if not np.all(np.isfinite(self.vertices)):
            bad = int(np.count_nonzero(~np.isfinite(self.vertices).all(axis=1)))
            raise ShapeDataError(f"{at}{bad} vertices contain non-finite values (nan/inf)")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3:
            raise ShapeDataError(f"{at}faces must be (F, 3), got {self.faces.shape}")
        if len(self.faces) == 0:
            raise ShapeDataError(f"{at}mesh has no faces")
        if self.faces.min() < 0 or self.faces.max() >= len(self.vertices):
            raise ShapeDataError(
                f"{at}face index out of range: faces reference "
                f"{int(self.faces.min())}..{int(self.faces.max())} "
                f"but there are {len(self.vertices)} vertices"
            )
        if self.face_part.shape != (len(self.faces),):
            raise ShapeDataError(f"{at}face_part must be ({len(self.faces)},), got {self.face_part.shape}")
        n_parts = len(self.part_labels)
        if n_parts == 0:
            raise ShapeDataError(f"{at}mesh has no parts")
        if len(self.part_names) not in (0, n_parts):
            raise ShapeDataError(f"{at}{len(self.part_names)} part names for {n_parts} parts")
        if self.face_part.min() < 0 or self.face_part.max() >= n_parts:
            raise ShapeDataError(
                f"{at}face_part ids must lie in 0..{n_parts - 1}, got "
                f"{int(self.face_part.min())}..{int(self.face_part.max())}"
            )
        counts = np.bincount(self.face_part, minlength=n_parts)
        empty = np.flatnonzero(counts == 0)
        if len(empty):
            names = [self.part_labels[i] for i in empty[:5]]
            raise ShapeDataError(f"{at}parts {empty.tolist()} {names} have no faces (empty part)")

    @property
    def n_parts(self) -> int:
        return len(self.part_labels)

    def part_faces(self, part: int) -> np.ndarray:
        """(F_k, 3) int64 faces of one part."""
        return self.faces[self.face_part == part]

    def face_areas(self) -> np.ndarray:
        """(F,) float64 triangle areas."""
        tri = self.vertices[self.faces]
        return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)

    def bounds(self) -> np.ndarray:
        """(2, 3) float64 min and max corner of the vertices used by faces."""
        used = self.vertices[np.unique(self.faces)]
        return np.stack([used.min(axis=0), used.max(axis=0)])

    def with_vertices(self, vertices: np.ndarray) -> SegmentedMesh:
        """A copy with new (V, 3) vertex positions (same topology and parts)."""
        return attrs.evolve(self, vertices=vertices)
