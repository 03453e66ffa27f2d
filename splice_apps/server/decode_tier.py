"""One decoder the editor meshes with, its recent meshes and its incremental chain.

The editor can draw with two: the main decoder (``final``) and, optionally, a faster one
(``preview``, e.g. the bundled ``fast`` checkpoint beside ``default``) whose mesh the page
shows the moment an edit lands, before the final mesh replaces it. Each tier keeps its
own cache and its own last mesh, because an incremental update
(:func:`~splice_neural.decoding.decode_mesh` with ``previous``) is only sound against a
mesh the same decoder made.

Not thread-safe on its own: :class:`~splice_apps.server.state.EditorState` holds one
decode lock for every tier, since two decodes at once on the same cores (torch's thread
pool) run far slower than one after the other.
"""

from __future__ import annotations

import time
from collections import OrderedDict

import attrs

from splice_core.backend import DecoderBackend
from splice_core.shape import PartShape
from splice_neural.decoding import decode_mesh
from splice_neural.meshing import MeshResult

#: Decoded meshes kept per tier (undo and redo of recent edits then cost nothing).
MESH_CACHE_SIZE = 16
#: The two qualities a mesh can have.
FINAL = "final"
PREVIEW = "preview"
QUALITIES = (FINAL, PREVIEW)


@attrs.frozen(eq=False)
class Decoded:
    """A decoded shape.

    Attributes:
        shape: the shape that was decoded.
        result: its mesh, or None when the shape has no valid parts.
        seconds: wall time the decode took.
        quality: ``final`` (the main decoder) or ``preview`` (the faster one).
    """

    shape: PartShape
    result: MeshResult | None
    seconds: float
    quality: str = FINAL

    @property
    def n_faces(self) -> int:
        return 0 if self.result is None else len(self.result.mesh.faces)


class DecodeTier:
    """Meshes of shapes with one backend, reusing the last one where an edit allows.

    Args:
        backend: the decoder backend.
        resolution: meshing grid resolution.
        method: ``coarse_to_fine`` or ``dense``.
        quality: what its meshes are called (:data:`QUALITIES`).
    """

    def __init__(self, backend: DecoderBackend, resolution: int, method: str, quality: str = FINAL) -> None:
        self.backend = backend
        self.resolution = resolution
        self.method = method
        self.quality = quality
        self.last: Decoded | None = None
        self._meshes: OrderedDict[int, Decoded] = OrderedDict()

    def cached(self, shape: PartShape) -> Decoded | None:
        """The mesh of ``shape`` if this tier has it."""
        found = self._meshes.get(id(shape))
        if found is None or found.shape is not shape:
            return None
        self._meshes.move_to_end(id(shape))
        return found

    def decode(self, shape: PartShape) -> Decoded:
        """The mesh of ``shape``, from the cache or decoded (the caller holds the decode lock)."""
        found = self.cached(shape)
        if found is not None:
            return found
        start = time.perf_counter()
        # Re-evaluate only where the edit can have changed the field, starting from the
        # last mesh this tier decoded (usually the shape just before the edit).
        reuse = {}
        if self.last is not None and self.last.result is not None:
            reuse = {"previous": self.last.result, "previous_shape": self.last.shape}
        result = (
            decode_mesh(shape, self.backend, resolution=self.resolution, method=self.method, follow_shape=True, **reuse)
            if shape.n_valid
            else None
        )
        decoded = Decoded(shape=shape, result=result, seconds=time.perf_counter() - start, quality=self.quality)
        self._meshes[id(shape)] = decoded  # holding the shape keeps its id from being reused
        while len(self._meshes) > MESH_CACHE_SIZE:
            self._meshes.popitem(last=False)
        self.last = decoded
        return decoded

    def forget(self) -> None:
        """Drop the incremental chain (a new session: the next mesh decodes in full)."""
        self.last = None
