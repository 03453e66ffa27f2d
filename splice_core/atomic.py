"""Atomic file writes: a crash mid-save leaves the previous file intact.

A save writes a temporary file beside the target (``.<name>.<random>.tmp``), flushes
and fsyncs it, renames it over the target (atomic on POSIX and Windows) and fsyncs the
directory, so after a power cut the file is the old one or the new one. Beyond that:

* a target that is a symbolic link is written *through*: the link stays and its target
  file is replaced (the temporary file lives beside that file);
* an existing target keeps its permission bits; a new file gets ``0o644`` (temporary
  files are created ``0o600``);
* temporary files that earlier, interrupted saves of the same target left behind are
  removed after a save succeeds (a second process saving the same file at the same
  moment would lose its temporary file and see an error; its old-or-new guarantee holds).
"""

from __future__ import annotations

import contextlib
import glob
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

#: Permission bits of a newly created file.
NEW_FILE_MODE = 0o644


def write_atomic(path: str | os.PathLike[str], write: Callable[[BinaryIO], None]) -> Path:
    """Call ``write(file)`` on a temporary file beside ``path``, then rename it into place.

    On any exception the temporary file is removed and the old file (if any) is untouched.
    Returns the path as given (a symbolic link stays a link).
    """
    given = Path(path)
    target = given.resolve() if given.is_symlink() else given
    target.parent.mkdir(parents=True, exist_ok=True)
    mode = stat.S_IMODE(target.stat().st_mode) if target.exists() else NEW_FILE_MODE
    handle, temp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(handle, "wb") as file:
            write(file)
            file.flush()
            os.fsync(file.fileno())
        os.chmod(temp_name, mode)
        os.replace(temp_name, target)
    except BaseException:
        Path(temp_name).unlink(missing_ok=True)
        raise
    _fsync_directory(target.parent)
    _sweep_stale_temporaries(target)
    return given


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Atomically write UTF-8 text."""
    return write_atomic(path, lambda file: file.write(text.encode("utf-8")))


def _fsync_directory(directory: Path) -> None:
    """Make the rename durable (POSIX); a no-op where directories cannot be opened (Windows)."""
    try:
        handle = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(handle)
    except OSError:
        pass
    finally:
        os.close(handle)


def _sweep_stale_temporaries(target: Path) -> None:
    for stale in target.parent.glob(f".{glob.escape(target.name)}.*.tmp"):
        with contextlib.suppress(OSError):
            stale.unlink()
