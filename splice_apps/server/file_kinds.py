"""Whether an existing file is of the kind a save or export would write, so replacing it is safe.

Reads at most a few kilobytes of a mesh, and a session file's header the way every
SPLICE reader does (``allow_pickle=False``, sizes checked before loading). Only regular
files qualify: a FIFO or a device is never opened.
"""

from __future__ import annotations

from pathlib import Path

from splice_core.errors import SpliceError
from splice_core.file_format import peek_format
from splice_core.session_file import SESSION_FORMAT

#: How much of an existing OBJ file is looked at.
OBJ_SNIFF_BYTES = 64 * 1024
#: Statements an OBJ file is made of (anything else means it is some other text).
OBJ_KEYWORDS = frozenset(
    {"v", "vn", "vt", "vp", "f", "l", "p", "o", "g", "s", "mtllib", "usemtl", "cstype", "deg", "curv", "surf"}
)


def is_session_file(path: Path) -> bool:
    """Whether ``path`` is a regular file holding a SPLICE session."""
    if not path.is_file():
        return False
    try:
        return peek_format(path) == SESSION_FORMAT
    except (SpliceError, OSError, ValueError, RecursionError, MemoryError):
        return False


def _head(path: Path, size: int) -> bytes:
    with path.open("rb") as file:
        return file.read(size)


def _looks_like_obj(head: bytes) -> bool:
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        return False
    lines = text.splitlines()
    if len(head) == OBJ_SNIFF_BYTES and lines:
        lines = lines[:-1]  # the last line may be cut off
    words = [line.split(maxsplit=1)[0] for line in lines if line.strip() and not line.lstrip().startswith("#")]
    return all(word in OBJ_KEYWORDS for word in words)


def is_mesh_file(path: Path, suffix: str) -> bool:
    """Whether ``path`` is a regular file in mesh format ``suffix`` (``.glb``, ``.obj``, ``.ply``)."""
    if not path.is_file():
        return False
    try:
        head = _head(path, OBJ_SNIFF_BYTES)
    except OSError:
        return False
    if suffix == ".glb":
        return head[:4] == b"glTF"
    if suffix == ".ply":
        return head.split(b"\n", 1)[0].strip() == b"ply"
    if suffix == ".obj":
        return _looks_like_obj(head)
    return False
