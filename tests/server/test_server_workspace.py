"""Workspace confinement and same-kind overwrites, without a server."""

import pytest
import trimesh

from splice_apps.server.errors import OutsideWorkspaceError, RefusedOverwriteError, status_for
from splice_apps.server.file_kinds import is_mesh_file, is_session_file
from splice_apps.server.workspace import Workspace
from splice_core import Editor, InvalidValueError, save_shape
from splice_core.errors import HistoryError, PartIndexError
from splice_core.samples import geometric_chair


@pytest.fixture
def workspace(tmp_path):
    (tmp_path / "ws").mkdir()
    (tmp_path / "outside").mkdir()
    return Workspace(tmp_path / "ws")


def test_paths_resolve_inside_the_workspace_only(workspace, tmp_path):
    assert workspace.resolve("a/b.glb") == workspace.root / "a/b.glb"
    assert workspace.resolve(workspace.root / "x") == workspace.root / "x"
    (workspace.root / "out").symlink_to(tmp_path / "outside", target_is_directory=True)
    (workspace.root / "loop").symlink_to(workspace.root / "loop")
    for path in ("../x", "a/../../x", str(tmp_path / "outside/x"), "out/x", "/"):
        with pytest.raises(OutsideWorkspaceError):
            workspace.resolve(path)
    for path in ("", "   ", "a\x00b", "loop/x"):
        with pytest.raises(InvalidValueError):
            workspace.resolve(path)
    assert not workspace.contains("../x") and workspace.contains("fine.session.npz")
    with pytest.raises(InvalidValueError, match="not an existing folder"):
        Workspace(tmp_path / "missing")


def test_session_targets(workspace):
    assert workspace.session_target("new.session.npz") == workspace.root / "new.session.npz"
    session = Editor(geometric_chair()).save(workspace.root / "old-name.npz")
    assert workspace.session_target("old-name.npz") == session  # an existing session keeps its name
    save_shape(geometric_chair(), workspace.root / "shape.session.npz")
    (workspace.root / "text.session.npz").write_text("hi")
    (workspace.root / "dir.session.npz").mkdir()
    for name in ("shape.session.npz", "text.session.npz", "dir.session.npz"):
        with pytest.raises(RefusedOverwriteError):
            workspace.session_target(name)
    for name in ("new.npz", "new.txt", "missing/x.session.npz", "."):
        with pytest.raises(InvalidValueError):
            workspace.session_target(name)


def test_mesh_kinds_are_recognised(workspace):
    box = trimesh.creation.box()
    for suffix in (".glb", ".obj", ".ply"):
        path = workspace.root / f"box{suffix}"
        path.write_bytes(box.export(file_type=suffix[1:]) if suffix != ".obj" else box.export(file_type="obj").encode())
        assert is_mesh_file(path, suffix) and workspace.export_target(path.name) == path
        other = {".glb": ".ply", ".ply": ".obj", ".obj": ".glb"}[suffix]
        assert not is_mesh_file(path, other)
    (workspace.root / "notes.obj").write_text("dear diary\n")
    with pytest.raises(RefusedOverwriteError):
        workspace.export_target("notes.obj")
    assert not is_session_file(workspace.root / "notes.obj") and not is_session_file(workspace.root / "nothing")


def test_errors_map_to_4xx_and_bugs_to_500():
    assert status_for(OutsideWorkspaceError("x")) == 403
    assert status_for(RefusedOverwriteError("x")) == 409
    assert status_for(HistoryError("x")) == 409
    assert status_for(PartIndexError("x")) == 400
    assert status_for(FileNotFoundError("x")) == 404
    assert status_for(TypeError("x")) == 500


def test_a_fresh_session_takes_a_name_no_file_has(workspace, tmp_path):
    root = workspace.root
    (root / "sub").mkdir()
    assert workspace.fresh_session(root / "sub" / "a.session.npz", "stool") == (
        root / "sub" / "stool.session.npz",
        root / "sub" / "stool.glb",
    )
    (root / "stool.glb").write_text("the user's own mesh")
    (root / "stool-2.session.npz").symlink_to(tmp_path / "outside" / "gone.npz")  # a dangling link counts
    assert workspace.fresh_session(root / "a.session.npz", "stool")[0] == root / "stool-3.session.npz"
    # beside a session outside the workspace: the workspace folder instead
    assert workspace.fresh_session(tmp_path / "outside" / "a.session.npz", "x")[0] == root / "x.session.npz"
    for stem in ("a/b", "..", ""):
        with pytest.raises(InvalidValueError):
            workspace.fresh_session(root / "a.session.npz", stem)
