"""Write a face-coloured mesh to GLB, OBJ or PLY, atomically, chosen by file suffix.

Each format keeps the colours as well as it can:

* PLY: face colours as a face property ``red green blue alpha`` (exact).
* GLB: glTF has no face colours, so every face gets its own three vertices carrying
  the face's colour as ``COLOR_0`` (exact, flat-shaded, ~3x the vertices).
* OBJ: no colour standard; vertices carry the common ``v x y z r g b`` extension, each
  vertex the mean colour of its faces (exact inside a part, blended along seams).
  Shared vertices are kept so the file stays a connected mesh.

Writing goes through :func:`splice_core.atomic.write_atomic`: a temporary file beside
the target, fsynced, then ``os.replace``, so a crash never leaves half a file.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

from splice_core.atomic import write_atomic
from splice_core.errors import InvalidValueError


def _glb_bytes(mesh: trimesh.Trimesh) -> bytes:
    if mesh.visual.kind == "face" and len(mesh.faces):
        colors = np.asarray(mesh.visual.face_colors)
        flat = trimesh.Trimesh(
            vertices=mesh.vertices[mesh.faces].reshape(-1, 3),
            faces=np.arange(3 * len(mesh.faces), dtype=np.int64).reshape(-1, 3),
            vertex_colors=np.repeat(colors, 3, axis=0),
            process=False,
        )
        return flat.export(file_type="glb")
    return mesh.export(file_type="glb")


def _obj_bytes(mesh: trimesh.Trimesh) -> bytes:
    text = mesh.export(file_type="obj", include_color=True, include_normals=False, include_texture=False)
    return text.encode("utf-8") if isinstance(text, str) else text


def _ply_bytes(mesh: trimesh.Trimesh) -> bytes:
    return mesh.export(file_type="ply", encoding="binary")


#: Suffix (lower case, with dot) -> function giving the file's bytes.
EXPORTERS: dict[str, Callable[[trimesh.Trimesh], bytes]] = {
    ".glb": _glb_bytes,
    ".obj": _obj_bytes,
    ".ply": _ply_bytes,
}


def export_mesh(mesh: trimesh.Trimesh, path: str | os.PathLike[str]) -> Path:
    """Write ``mesh`` to ``path`` in the format its suffix names (``.glb .obj .ply``).

    Args:
        mesh: vertices (V, 3), faces (F, 3), ideally face colours (F, 4) uint8.
        path: target file; parent folders are created.
    Returns:
        The path written.
    Raises:
        InvalidValueError: unknown suffix, or a mesh without faces (nothing is written).
    """
    target = Path(path)
    suffix = target.suffix.lower()
    exporter = EXPORTERS.get(suffix)
    if exporter is None:
        raise InvalidValueError(
            f"cannot export mesh to {str(target)!r}: unknown suffix {suffix or '(none)'!r}; "
            f"use one of {', '.join(sorted(EXPORTERS))}"
        )
    if len(mesh.faces) == 0:
        raise InvalidValueError(f"cannot export mesh to {str(target)!r}: it has no faces")
    data = exporter(mesh)
    return write_atomic(target, lambda file: file.write(data))
