import json
import zipfile

import numpy as np
import pytest
from hypothesis import given

from splice_core import (
    Editor,
    FileVersionError,
    ShapeFileError,
    file_format,
    load_session,
    load_shape,
    save_session,
    save_shape,
)
from tests.strategies import shapes, small_chair


@given(shapes())
def test_shape_file_round_trip_is_bit_exact(tmp_path_factory, shape):
    path = tmp_path_factory.mktemp("shape") / "s.shape.npz"
    save_shape(shape, path)
    loaded = load_shape(path)
    assert loaded == shape
    for a, b in zip(loaded.parts, shape.parts, strict=True):
        assert a.g.pack().tobytes() == b.g.pack().tobytes() and a.z.tobytes() == b.z.tobytes()


def test_session_round_trip_is_bit_exact_and_replays(tmp_path, registry):
    editor = Editor(small_chair(), registry=registry, max_history=10, seed=7)
    editor.add_reference("donor", small_chair())
    editor.apply("rotate", parts="leg", axis=(0.3, 1, 0), degrees=33.3)
    editor.apply("mix", source="donor", take="back", replace=0)
    editor.apply("copy", parts=1, offset=(0.1, 0, 0))
    editor.undo()
    editor.save(tmp_path / "s.npz")
    loaded = Editor.open(tmp_path / "s.npz", registry=registry)
    assert loaded.shape == editor.shape and loaded.history.cursor == 2 and loaded.seed == 7
    assert loaded.history.entries == editor.history.entries and loaded.history.max_length == 10
    assert loaded.replay() == editor.shape
    loaded.redo()
    assert loaded.shape == editor.history.entries[2].shape


def write_header(path, header, arrays=None):
    np.savez(path, header=np.array(json.dumps(header)), **(arrays or {}))


def test_bad_files_raise_specific_errors(tmp_path):
    good = save_shape(small_chair(), tmp_path / "good.npz")
    with pytest.raises(ShapeFileError, match="no such file"):
        load_shape(tmp_path / "missing.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(ShapeFileError, match="text.npz: not a readable SPLICE file"):
        load_shape(tmp_path / "text.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(ShapeFileError, match="truncated.npz"):
        load_shape(truncated)
    write_header(tmp_path / "v9.npz", {"format": "splice-shape", "version": 9})
    with pytest.raises(FileVersionError, match="version 9 is not supported"):
        load_shape(tmp_path / "v9.npz")
    with pytest.raises(ShapeFileError, match="expected a 'splice-session' file, found format 'splice-shape'"):
        load_session(good)
    np.savez(tmp_path / "noheader.npz", z=np.zeros(3))
    with pytest.raises(ShapeFileError, match="no header"):
        load_shape(tmp_path / "noheader.npz")


def test_pickled_arrays_are_refused(tmp_path):
    path = tmp_path / "pickle.npz"
    np.savez(path, header=np.array(json.dumps({"format": "splice-shape", "version": 1})), z=np.array([object()]))
    with pytest.raises(ShapeFileError, match="pickle.npz: array .z.npy. has dtype object, not plain numbers"):
        load_shape(path)


def test_invalid_values_in_a_file_are_reported(tmp_path):
    path = save_shape(small_chair(), tmp_path / "s.npz")
    header, arrays = file_format.read_container(path, "splice-shape")
    arrays["g"][1, 6:15] = np.diag([1.0, 1.0, -1.0]).ravel()  # a reflection
    write_header(tmp_path / "bad.npz", {**header}, arrays)
    with pytest.raises(ShapeFileError, match="bad.npz: malformed shape data.*right-handed"):
        load_shape(tmp_path / "bad.npz")
    del arrays["valid"]
    write_header(tmp_path / "missing_key.npz", header, arrays)
    with pytest.raises(ShapeFileError, match="missing_key.npz: malformed"):
        load_shape(tmp_path / "missing_key.npz")


def test_crash_mid_save_leaves_previous_file_intact(tmp_path, monkeypatch, registry):
    editor = Editor(small_chair(), registry=registry)
    path = editor.save(tmp_path / "s.npz")
    before = path.read_bytes()
    editor.apply("delete", parts=0)

    def crash(file, **arrays):
        file.write(b"PK partial")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", crash)
    with pytest.raises(OSError, match="disk full"):
        editor.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.npz"]  # no temp file left behind
    monkeypatch.undo()
    assert zipfile.is_zipfile(path)


def test_save_session_on_a_bare_history(tmp_path):
    from splice_core import History

    save_session(History(small_chair()), tmp_path / "h.npz")
    history, extra = load_session(tmp_path / "h.npz")
    assert history.current == small_chair() and extra == {}
