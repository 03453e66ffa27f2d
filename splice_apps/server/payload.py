"""A decoded mesh as JSON for the page: typed arrays, base64-encoded, little-endian."""

from __future__ import annotations

import base64
from typing import Any

import numpy as np

from splice_apps.server.decode_tier import Decoded
from splice_neural.meshing.heat_scale import heat_colors, heat_stops_hex


def _b64(array: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()).decode()


def mesh_payload(version: int, decoded: Decoded) -> dict[str, Any]:
    """The mesh of shape version ``version``.

    Returns:
        ``{"version", "quality", "n_vertices", "n_faces", "seconds", "timings",
        "vertices"}`` (V*3 float32), ``"faces"`` (F*3 uint32), ``"face_part"`` (F int32,
        -1 where unknown) and ``"colors"`` (F*3 uint8 RGB), each base64 of the raw bytes.
        ``quality`` is ``final`` or ``preview`` (:mod:`.decode_tier`).
    """
    result = decoded.result
    if result is None or len(result.mesh.faces) == 0:
        vertices = np.zeros((0, 3), np.float32)
        faces = np.zeros((0, 3), np.uint32)
        face_part = np.zeros(0, np.int32)
        colors = np.zeros((0, 3), np.uint8)
        timings: dict[str, float] = {} if result is None else dict(result.timings)
    else:
        mesh = result.mesh
        vertices, faces = mesh.vertices, mesh.faces
        n_faces = len(faces)
        face_part = result.face_part if result.face_part is not None else np.full(n_faces, -1)
        if mesh.visual.kind == "face":
            colors = np.asarray(mesh.visual.face_colors)[:, :3]
        else:
            colors = np.full((n_faces, 3), 190)
        timings = dict(result.timings)
    return {
        "version": int(version),
        "quality": decoded.quality,
        "n_vertices": len(vertices),
        "n_faces": len(faces),
        "seconds": decoded.seconds,
        "timings": timings,
        "vertices": _b64(vertices, "float32"),
        "faces": _b64(faces, "uint32"),
        "face_part": _b64(face_part, "int32"),
        "colors": _b64(colors, "uint8"),
    }


def attention_payload(version: int, part: int, weights: np.ndarray) -> dict[str, Any]:
    """The decoder's attention to part ``part`` at the vertices of mesh version ``version``.

    Returns:
        ``{"version", "part", "n_vertices", "max"}``, ``"attention"`` (V float32 weights
        in [0, 1], vertex order of ``/api/mesh``), ``"colors"`` (V*3 uint8 RGB on the heat
        scale) and ``"scale"`` (the scale's stops as ``#rrggbb``, weight 0 first).
    """
    weights = np.asarray(weights, np.float32).reshape(-1)
    return {
        "version": int(version),
        "part": int(part),
        "n_vertices": len(weights),
        "max": float(weights.max()) if len(weights) else 0.0,
        "attention": _b64(weights, "float32"),
        "colors": _b64(heat_colors(weights)[:, :3], "uint8"),
        "scale": heat_stops_hex(),
    }
