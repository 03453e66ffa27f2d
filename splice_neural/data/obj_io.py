"""A small, strict Wavefront OBJ reader (``v``, ``f``, ``o`` and ``g`` lines).

Used for PartNet's ``objs/*.obj`` files (:func:`read_obj`, plain ``v x y z`` /
``f a b c``) and for segmented OBJ files (:func:`read_obj_groups`), whose ``o`` objects
and ``g`` groups are the parts. Polygons are fan-triangulated; ``f 1/2/3 ...`` and
negative (relative) indices are accepted; texture, normal, material and smoothing lines
are ignored.
"""

from __future__ import annotations

from pathlib import Path

import attrs
import numpy as np

from splice_neural.data.errors import ShapeDataError

#: Name OBJ gives a ``g``/``o`` statement without a name.
DEFAULT_GROUP = "default"


@attrs.frozen(eq=False)
class ObjGroups:
    """An OBJ file with its faces grouped by ``o``/``g`` statement.

    Attributes:
        vertices: (V, 3) float64, shared by all groups (OBJ indices are file-global).
        faces: (F, 3) int64, 0-based, fan-triangulated, in file order.
        face_group: (F,) int64 index into ``names`` of the statement each face follows.
        names: one per statement that has faces, in file order; every ``g``/``o`` line
            opens a new group even when its name repeats (five ``g leg`` are five
            groups). Faces before the first statement form a group named None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_group: np.ndarray
    names: tuple[str | None, ...]


def read_obj(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read one OBJ file as a single mesh (groups ignored).

    Returns:
        vertices: (V, 3) float64.
        faces: (F, 3) int64, 0-based, fan-triangulated.

    Raises:
        ShapeDataError: missing/unreadable file, malformed lines, non-finite vertices,
            or a face index out of range; the message names the file.
    """
    groups = read_obj_groups(path)
    return groups.vertices, groups.faces


def read_obj_groups(path: str | Path) -> ObjGroups:
    """Read one OBJ file keeping which ``o``/``g`` statement each face belongs to.

    A ``g`` line naming several groups (``g leg front``) is one group whose name is the
    rest of the line.

    Raises:
        ShapeDataError: as :func:`read_obj`.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise ShapeDataError(f"{path}: file not found") from None
    except OSError as exc:
        raise ShapeDataError(f"{path}: cannot read file ({exc})") from exc

    vertex_rows: list[list[str]] = []
    faces: list[list[int]] = []
    face_group: list[int] = []
    names: list[str | None] = [None]
    for line_no, raw in enumerate(text.splitlines(), start=1):
        tokens = raw.split()
        if not tokens:
            continue
        key = tokens[0]
        if key == "v":
            vertex_rows.append(tokens[1:4])
        elif key == "f":
            try:
                refs = [int(tok.split("/")[0]) for tok in tokens[1:]]
            except ValueError:
                raise ShapeDataError(f"{path}:{line_no}: malformed face line {raw.strip()!r}") from None
            if len(refs) < 3:
                raise ShapeDataError(f"{path}:{line_no}: face with fewer than 3 vertices")
            if 0 in refs:
                raise ShapeDataError(f"{path}:{line_no}: face index 0 (OBJ is 1-based)")
            n_before = len(vertex_rows)
            idx = [r - 1 if r > 0 else n_before + r for r in refs]
            faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
            face_group.extend([len(names) - 1] * (len(idx) - 2))
        elif key in ("o", "g"):
            names.append(" ".join(tokens[1:]) or DEFAULT_GROUP)

    try:
        if any(len(row) != 3 for row in vertex_rows):
            raise ValueError("a vertex needs three coordinates")
        vertices = np.array(vertex_rows, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        raise ShapeDataError(f"{path}: malformed vertex line") from None
    face_array = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not np.all(np.isfinite(vertices)):
        raise ShapeDataError(f"{path}: non-finite vertex coordinates (nan/inf)")
    if len(face_array) and (face_array.min() < 0 or face_array.max() >= len(vertices)):
        bad = face_array[(face_array < 0) | (face_array >= len(vertices))][0]
        raise ShapeDataError(f"{path}: face index {int(bad) + 1} out of range ({len(vertices)} vertices)")
    # Statements without faces (``o chair`` right before ``g seat``) are no parts.
    groups = np.asarray(face_group, dtype=np.int64)
    used, renumbered = np.unique(groups, return_inverse=True)
    return ObjGroups(
        vertices=vertices,
        faces=face_array,
        face_group=renumbered.astype(np.int64).reshape(-1),
        names=tuple(names[k] for k in used),
    )
