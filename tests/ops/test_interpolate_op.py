"""The ``interpolate`` op: ends exact, pairing, validation that keeps the editor unchanged, replay."""

from __future__ import annotations

import json

import attrs
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from splice_core import Editor, OpContext, PartIndexError, SpliceError, UnknownLabelError
from splice_core.interpolation import interpolate_part
from splice_ops import InterpolateOp, MoveOp, RotateOp
from tests.strategies import assert_shapes_close, shapes, small_chair


def reference_chair():
    """The small chair moved, turned and with other codes: every part differs from the original's."""
    shape = RotateOp(parts="*", axis=(0, 1, 0), degrees=40).apply(small_chair(), OpContext())
    shape = MoveOp(parts="*", offset=(0.05, -0.02, 0.01)).apply(shape, OpContext())
    return shape.replace_parts({i: attrs.evolve(p, z=p.z + 1.5) for i, p in enumerate(shape)})


CTX = OpContext(shapes={"ref": reference_chair()})


def test_t0_is_the_identity_and_t1_takes_the_reference_code():
    shape, ref = small_chair(), reference_chair()
    assert InterpolateOp(source="ref", parts="*", t=0).apply(shape, CTX) == shape
    full = InterpolateOp(source="ref", parts="back", t=1).apply(shape, CTX)
    assert np.array_equal(full[1].z, ref[1].z) and full[1].g == shape[1].g  # the code only
    assert full.parts[0] is shape.parts[0]  # untouched parts are shared
    posed = InterpolateOp(source="ref", parts="back", t=1, pose=True).apply(shape, CTX)
    assert np.array_equal(posed[1].z, ref[1].z) and posed[1].g == ref[1].g and posed[1].label == "back"


def test_reference_part_by_label_or_index_and_pairing():
    shape, ref = small_chair(), reference_chair()
    by_index = InterpolateOp(source="ref", parts=0, towards=1, t=1).apply(shape, CTX)
    assert np.array_equal(by_index[0].z, ref[1].z)
    by_label = InterpolateOp(source="ref", parts=[0, "back"], towards="seat", t=1).apply(shape, CTX)
    assert np.array_equal(by_label[0].z, ref[0].z) and np.array_equal(by_label[1].z, ref[0].z)
    legs = InterpolateOp(source="ref", parts="leg", t=0.5).apply(shape, CTX)  # towards defaults to parts
    for i in (2, 3):  # leg k goes towards the reference's leg k
        np.testing.assert_allclose(legs[i].z, (shape[i].z.astype(np.float64) + ref[i].z) / 2, rtol=1e-6)
    with pytest.raises(SpliceError, match="2 parts to change but 3 reference parts"):
        InterpolateOp(source="ref", parts="leg", towards=[0, 1, 2], t=0.5).apply(shape, CTX)


@given(shapes(), st.floats(0, 1, allow_nan=False), st.booleans())
def test_t_then_the_inverse_from_the_reference_side_agree(shape, t, pose):
    # Moving shape towards ref by t lands where moving ref towards shape by 1 - t does.
    ref = MoveOp(parts="*", offset=(0.1, 0, -0.1)).apply(shape, OpContext())
    ref = ref.replace_parts({i: attrs.evolve(p, z=-p.z) for i, p in enumerate(ref)})
    there = InterpolateOp(source="b", parts="*", towards=list(range(len(shape))), t=t, pose=pose)
    back = InterpolateOp(source="a", parts="*", towards=list(range(len(shape))), t=1 - t, pose=pose)
    forward = there.apply(shape, OpContext(shapes={"b": ref}))
    backward = back.apply(ref, OpContext(shapes={"a": shape}))
    for p, q in zip(forward, backward, strict=True):
        np.testing.assert_allclose(p.z, q.z, atol=1e-5)
        if pose:
            np.testing.assert_allclose(p.g.center, q.g.center, atol=1e-12)
            np.testing.assert_allclose(p.g.rotation, q.g.rotation, atol=1e-9)
    # and matches the part-level function it is built on
    assert forward[0] == interpolate_part(shape[0], ref[0], t, pose=pose)


@pytest.mark.parametrize(
    ("params", "error", "message"),
    [
        ({"t": 1.5}, SpliceError, r"t: must lie in \[0, 1\]"),
        ({"t": -0.01}, SpliceError, r"t: must lie in \[0, 1\]"),
        ({"t": float("nan")}, SpliceError, "t: must be finite"),
        ({"t": "half"}, SpliceError, "t: expected a number"),
        ({"t": 0.5, "pose": "yes"}, SpliceError, "pose: expected true or false"),
        ({"t": 0.5, "towards": "wheel"}, UnknownLabelError, "in source 'ref': no valid part is labelled 'wheel'"),
        ({"t": 0.5, "towards": 9}, PartIndexError, "in source 'ref': part index 9 out of range"),
        ({"t": 0.5, "source": "nothing"}, SpliceError, "no reference shape named 'nothing'"),
        ({"t": 0.5, "source": "wide"}, SpliceError, "latent size 7, this shape 4"),
        ({"t": 0.5, "parts": "wheel"}, UnknownLabelError, "no valid part is labelled 'wheel'"),
    ],
)
def test_bad_parameters_are_clear_errors_and_keep_shape_and_history(registry, params, error, message):
    editor = Editor(small_chair(), registry=registry)
    editor.add_reference("ref", reference_chair())
    wide = small_chair().replace_parts({i: attrs.evolve(p, z=np.zeros(7)) for i, p in enumerate(small_chair())})
    editor.add_reference("wide", wide)
    editor.apply("move", parts=0, offset=(0, 0.1, 0))
    before, entries = editor.shape, editor.history.entries
    with pytest.raises(error, match=message):
        editor.apply("interpolate", **{"source": "ref", "parts": "back", **params})
    assert editor.shape is before and editor.history.entries == entries


def test_params_round_trip_and_the_op_is_listed(registry):
    op = InterpolateOp(source="ref", parts="leg", towards=[2, 3], t=0.25, pose=True)
    assert InterpolateOp.from_params(json.loads(json.dumps(op.params()))) == op
    assert registry.ops["interpolate"] is InterpolateOp and op.referenced_shapes() == ("ref",)


def test_a_session_with_interpolate_replays_exactly(tmp_path, registry):
    editor = Editor(small_chair(), registry=registry, seed=3)
    editor.add_reference("ref", reference_chair())
    editor.apply("interpolate", source="ref", parts="back", t=0.3)
    editor.apply("move", parts="leg", offset=(0, -0.05, 0))
    editor.apply("interpolate", source="ref", parts="leg", t=0.7, pose=True)
    editor.save(tmp_path / "s.session.npz")
    reopened = Editor.open(tmp_path / "s.session.npz", registry=registry)  # no references added: they are stored
    assert reopened.replay() == editor.shape
    assert_shapes_close(reopened.shape, editor.shape, atol=0)
