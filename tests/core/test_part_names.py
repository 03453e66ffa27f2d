"""A part's raw name (``Part.name``) survives shape and session files; older files read as None."""

from __future__ import annotations

import json

import attrs
import numpy as np

from splice_core import Editor, file_format, load_shape, save_shape
from tests.strategies import small_chair


def named_chair():
    shape = small_chair()
    names = ["Seat", "Back.001", "leg_4", None]
    return shape.replace_parts({i: attrs.evolve(p, name=n) for i, (p, n) in enumerate(zip(shape, names, strict=True))})


def test_names_round_trip_through_shape_and_session_files(tmp_path, registry):
    shape = named_chair()
    loaded = load_shape(save_shape(shape, tmp_path / "s.shape.npz"))
    assert loaded == shape and [p.name for p in loaded] == ["Seat", "Back.001", "leg_4", None]
    editor = Editor(shape, registry=registry)
    editor.apply("move", parts="leg", offset=(0, 0.1, 0))
    editor.save(tmp_path / "s.session.npz")
    reopened = Editor.open(tmp_path / "s.session.npz", registry=registry)
    assert [p.name for p in reopened.shape] == ["Seat", "Back.001", "leg_4", None]
    assert reopened.replay() == editor.shape


def test_a_file_written_before_names_reads_as_no_names(tmp_path):
    path = save_shape(named_chair(), tmp_path / "s.shape.npz")
    header, arrays = file_format.read_container(path, "splice-shape")
    del header["shape"]["names"]  # what an older SPLICE wrote
    np.savez(tmp_path / "old.npz", header=np.array(json.dumps(header)), **arrays)
    old = load_shape(tmp_path / "old.npz")
    assert [p.name for p in old] == [None] * 4 and [p.label for p in old] == list(small_chair().labels)
