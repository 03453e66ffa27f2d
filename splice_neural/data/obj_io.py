"""A small, strict Wavefront OBJ reader (``v`` and ``f`` lines only).

Used for PartNet's ``objs/*.obj`` files, which are plain ``v x y z`` / ``f a b c``
files. Polygons are fan-triangulated; ``f 1/2/3 ...`` and negative (relative)
indices are accepted; texture, normal, group and material lines are ignored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splice_neural.data.errors import ShapeDataError


def read_obj(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read one OBJ file.

    Returns:
        vertices: (V, 3) float64.
        faces: (F, 3) int64, 0-based, fan-triangulated.

    Raises:
        ShapeDataError: missing/unreadable file, malformed lines, non-finite vertices,
            or a face index out of range; the message names the file.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise ShapeDataError(f"{path}: file not found") from None
    except OSError as exc:
        raise ShapeDataError(f"{path}: cannot read file ({exc})") from exc

    vertex_rows: list[str] = []
    faces: list[list[int]] = []
    for line_no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if line.startswith("v "):
            vertex_rows.append(line[2:])
        elif line.startswith("f "):
            try:
                refs = [int(tok.split("/")[0]) for tok in line[2:].split()]
            except ValueError:
                raise ShapeDataError(f"{path}:{line_no}: malformed face line {line!r}") from None
            if len(refs) < 3:
                raise ShapeDataError(f"{path}:{line_no}: face with fewer than 3 vertices")
            n_before = len(vertex_rows)
            idx = [r - 1 if r > 0 else n_before + r for r in refs]
            if 0 in refs:
                raise ShapeDataError(f"{path}:{line_no}: face index 0 (OBJ is 1-based)")
            faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))

    try:
        vertices = np.array(
            [row.split()[:3] for row in vertex_rows], dtype=np.float64
        ).reshape(-1, 3)
    except ValueError:
        raise ShapeDataError(f"{path}: malformed vertex line") from None
    face_array = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not np.all(np.isfinite(vertices)):
        raise ShapeDataError(f"{path}: non-finite vertex coordinates (nan/inf)")
    if len(face_array) and (face_array.min() < 0 or face_array.max() >= len(vertices)):
        bad = face_array[(face_array < 0) | (face_array >= len(vertices))][0]
        raise ShapeDataError(
            f"{path}: face index {int(bad) + 1} out of range ({len(vertices)} vertices)"
        )
    return vertices, face_array
