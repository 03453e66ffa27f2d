"""Forged shape and session files: a clear ShapeFileError naming the file, never another exception."""

import contextlib
import io
import json
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from splice_core import Editor, load_shape
from splice_core.errors import ShapeFileError, SpliceError
from splice_core.file_format import MAX_ARRAY_BYTES
from splice_core.samples import geometric_chair
from splice_core.session_file import load_session


def _npy_header_only(shape, dtype="<f4") -> bytes:
    """An .npy member whose header claims ``shape`` but holds no data."""
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(buffer, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buffer.getvalue()


def _session_bytes(tmp_path) -> bytes:
    editor = Editor(geometric_chair(dim_z=4))
    editor.apply("move", parts=0, offset=(0.1, 0, 0))
    editor.save(tmp_path / "good.session.npz")
    return (tmp_path / "good.session.npz").read_bytes()


def _rewrite(source: bytes, replace: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(source)) as old, zipfile.ZipFile(out, "w") as new:
        for item in old.infolist():
            new.writestr(item.filename, replace.pop(item.filename, old.read(item.filename)))
        for name, data in replace.items():
            new.writestr(name, data)
    return out.getvalue()


def _header(payload: dict) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.array(json.dumps(payload)))
    return buffer.getvalue()


def test_a_header_claiming_a_huge_array_is_refused_before_allocating(tmp_path):
    forged = _rewrite(_session_bytes(tmp_path), {"original/z.npy": _npy_header_only((6, 10**12))})
    (tmp_path / "huge.session.npz").write_bytes(forged)
    with pytest.raises(ShapeFileError, match=f"huge.session.npz.*more than {MAX_ARRAY_BYTES // 2**20} MB"):
        load_session(tmp_path / "huge.session.npz")


def test_complex_and_object_arrays_are_refused(tmp_path):
    buffer = io.BytesIO()
    np.save(buffer, np.zeros((6, 4), np.complex64))
    forged = _rewrite(_session_bytes(tmp_path), {"original/z.npy": buffer.getvalue()})
    (tmp_path / "complex.session.npz").write_bytes(forged)
    with pytest.raises(ShapeFileError, match="not plain numbers"):
        load_session(tmp_path / "complex.session.npz")


@pytest.mark.parametrize(
    "change",
    [
        lambda h: {**h, "cursor": float("inf")},
        lambda h: {**h, "extra": [1, 2]},
        lambda h: {**h, "entries": [{**h["entries"][0], "seed": float("inf")}]},
        lambda h: {**h, "entries": "not a list"},
    ],
)
def test_forged_session_fields_are_shape_file_errors(tmp_path, change):
    good = _session_bytes(tmp_path)
    with zipfile.ZipFile(io.BytesIO(good)) as archive:
        header = json.loads(str(np.load(io.BytesIO(archive.read("header.npy")))))
    (tmp_path / "forged.session.npz").write_bytes(_rewrite(good, {"header.npy": _header(change(header))}))
    with pytest.raises(ShapeFileError, match="forged.session.npz"):
        load_session(tmp_path / "forged.session.npz")


def test_a_deeply_nested_header_is_a_shape_file_error(tmp_path):
    deep = "[" * 200_000 + "]" * 200_000
    buffer = io.BytesIO()
    np.save(buffer, np.array(deep))
    (tmp_path / "deep.shape.npz").write_bytes(_rewrite(_session_bytes(tmp_path), {"header.npy": buffer.getvalue()}))
    with pytest.raises(ShapeFileError, match="deep.shape.npz"):
        load_shape(tmp_path / "deep.shape.npz")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    key=st.sampled_from(["cursor", "extra", "entries", "original", "max_length", "version", "format"]),
    value=st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
        max_leaves=8,
    ),
)
def test_any_forged_header_field_is_a_splice_error_or_loads(tmp_path, key, value):
    good = _session_bytes(tmp_path)
    with zipfile.ZipFile(io.BytesIO(good)) as archive:
        header = json.loads(str(np.load(io.BytesIO(archive.read("header.npy")))))
    header[key] = value
    path = tmp_path / "fuzz.session.npz"
    path.write_bytes(_rewrite(good, {"header.npy": _header(header)}))
    with contextlib.suppress(SpliceError):
        load_session(path)
