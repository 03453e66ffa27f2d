"""The one folder the editor's HTTP API may read and write: the workspace.

Anyone who can reach the server can name a path in a save, export or mix-source
request, so every such path is checked here before a file is touched:

* it is resolved (relative paths against the workspace, every symbolic link followed)
  and must lie inside the workspace, so neither ``..`` nor a link leads out;
* it must have the expected suffix (:data:`SESSION_SUFFIX` for a new session file,
  one of :data:`~splice_neural.meshing.export.EXPORTERS` for a mesh, ``.npz`` for a source);
* its folder must already exist: nothing creates directories;
* an existing file is replaced only when it is a SPLICE file of the same kind (a
  session by a session, a ``.glb`` by a ``.glb``), never a text file or a folder.

An imported mesh opens as a new session under a name no file has yet
(:meth:`Workspace.fresh_session`), so an import never replaces anything.

Paths outside the workspace are refused without looking at them, so a request learns
nothing about files elsewhere. The checks and the write are not one atomic step; the
workspace is meant to be a folder only the user writes to.
"""

from __future__ import annotations

import os
from pathlib import Path

import attrs

from splice_apps.server.errors import OutsideWorkspaceError, RefusedOverwriteError
from splice_apps.server.file_kinds import is_mesh_file, is_session_file
from splice_core.errors import InvalidValueError
from splice_neural.meshing.export import EXPORTERS

#: Suffix of a new session file (an existing session file may have any ``.npz`` name).
SESSION_SUFFIX = ".session.npz"
#: Suffix of a shape or session file to mix parts from.
SOURCE_SUFFIX = ".npz"
#: Suffix of the default mesh export of a new session.
EXPORT_SUFFIX = ".glb"
#: :meth:`Workspace.fresh_session` tries ``stem``, ``stem-2``, ... up to this many names.
MAX_FRESH_NAMES = 1000


def _existing_directory(path: str | os.PathLike[str]) -> Path:
    resolved = Path(path).resolve()
    if not resolved.is_dir():
        raise InvalidValueError(f"workspace {str(path)!r} is not an existing folder")
    return resolved


@attrs.frozen
class Workspace:
    """The folder the API's file operations are confined to.

    Args:
        root: an existing folder (resolved on construction).
    """

    root: Path = attrs.field(converter=_existing_directory)

    def resolve(self, path: str | os.PathLike[str]) -> Path:
        """``path`` (relative to the workspace, or absolute) with every link resolved; inside the workspace.

        Raises:
            OutsideWorkspaceError: it resolves outside.
            InvalidValueError: it cannot be resolved (empty, a NUL byte, a link loop).
        """
        text = os.fspath(path)
        if not str(text).strip():
            raise InvalidValueError("empty path")
        given = Path(text)
        try:
            resolved = (given if given.is_absolute() else self.root / given).resolve()
        except (OSError, RuntimeError, ValueError) as error:  # RuntimeError: a symlink loop on 3.11/3.12
            raise InvalidValueError(f"{text!r}: not a usable path ({error})") from error
        if not resolved.is_relative_to(self.root):
            raise OutsideWorkspaceError(f"{text!r} is outside the workspace {str(self.root)!r}")
        return resolved

    def _writable(self, path: str | os.PathLike[str]) -> Path:
        target = self.resolve(path)
        if target == self.root:
            raise InvalidValueError(f"{os.fspath(path)!r} is the workspace folder itself, not a file")
        if not target.parent.is_dir():
            raise InvalidValueError(f"{os.fspath(path)!r}: folder {str(target.parent)!r} does not exist")
        return target

    def session_target(self, path: str | os.PathLike[str]) -> Path:
        """Where to save a session given ``path``: a new ``*.session.npz`` or an existing session file."""
        target = self._writable(path)
        if target.exists():
            if not is_session_file(target):
                raise RefusedOverwriteError(f"{os.fspath(path)!r} exists and is not a SPLICE session file")
            return target
        if not target.name.lower().endswith(SESSION_SUFFIX):
            raise InvalidValueError(f"{os.fspath(path)!r}: a session file's name must end in {SESSION_SUFFIX}")
        return target

    def export_target(self, path: str | os.PathLike[str]) -> Path:
        """Where to write a mesh given ``path``: ``.glb``, ``.obj`` or ``.ply``, new or a mesh of that format."""
        target = self._writable(path)
        suffix = target.suffix.lower()
        if suffix not in EXPORTERS:
            raise InvalidValueError(
                f"{os.fspath(path)!r}: a mesh file's name must end in one of {', '.join(sorted(EXPORTERS))}"
            )
        if target.exists() and not is_mesh_file(target, suffix):
            raise RefusedOverwriteError(f"{os.fspath(path)!r} exists and is not a {suffix} mesh file")
        return target

    def source_file(self, path: str | os.PathLike[str]) -> Path:
        """An existing shape or session file (``.npz``) to mix parts from."""
        source = self.resolve(path)
        if source.suffix.lower() != SOURCE_SUFFIX:
            raise InvalidValueError(f"{os.fspath(path)!r}: a shape or session file's name ends in {SOURCE_SUFFIX}")
        if not source.is_file():
            raise InvalidValueError(f"{os.fspath(path)!r}: no such file in the workspace")
        return source

    def fresh_session(self, near: str | os.PathLike[str], stem: str) -> tuple[Path, Path]:
        """Paths for a new session named after ``stem`` and its mesh export, where no file is yet.

        Args:
            near: a path whose folder gets the files (the current session file; a
                relative one is taken from the current directory, as a save takes it)
                when that folder is in the workspace; else the workspace folder.
            stem: a file-name-safe stem (no folders).
        Returns:
            ``(folder / f"{name}.session.npz", folder / f"{name}.glb")`` for the first of
            ``stem``, ``stem-2``, ``stem-3``, ... for which neither file exists.
        """
        if Path(stem).name != stem or not stem.strip(". "):
            raise InvalidValueError(f"{stem!r} is not a plain file name")
        folder = Path(near).resolve().parent
        if not (folder.is_relative_to(self.root) and folder.is_dir()):
            folder = self.root
        for k in range(1, MAX_FRESH_NAMES + 1):
            name = stem if k == 1 else f"{stem}-{k}"
            session = folder / f"{name}{SESSION_SUFFIX}"
            export = folder / f"{name}{EXPORT_SUFFIX}"
            if not session.exists() and not export.exists() and not session.is_symlink() and not export.is_symlink():
                return self.session_target(session), self.export_target(export)
        raise InvalidValueError(f"no free name for a session from {stem!r} in {str(folder)!r}")

    def contains(self, path: str | os.PathLike[str]) -> bool:
        """Whether ``path`` resolves inside the workspace."""
        try:
            self.resolve(path)
        except (OutsideWorkspaceError, InvalidValueError):
            return False
        return True
