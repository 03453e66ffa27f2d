import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from splice_core import InvalidValueError, OpContext
from splice_core.geometry import is_rotation_matrix
from splice_ops import CopyOp, DeleteOp, MixOp, MoveOp, RotateOp, ScaleOp
from tests.strategies import assert_shapes_close, shapes, small_chair, vectors

CTX = OpContext()
angles = st.floats(min_value=-360, max_value=360, allow_nan=False)
axes = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda a: np.linalg.norm(a) > 1e-2)
factors = st.tuples(*[st.floats(0.2, 5.0, allow_nan=False)] * 3)


def test_move_translates_only_selected_parts():
    shape = small_chair()
    moved = MoveOp(parts="leg", offset=(0, 0.1, 0)).apply(shape, CTX)
    np.testing.assert_allclose(moved[2].g.center - shape[2].g.center, [0, 0.1, 0])
    assert moved.parts[0] is shape.parts[0]


@given(shapes(), vectors, vectors)
def test_moves_compose(shape, a, b):
    twice = MoveOp(parts="*", offset=b).apply(MoveOp(parts="*", offset=a).apply(shape, CTX), CTX)
    once = MoveOp(parts="*", offset=np.add(a, b)).apply(shape, CTX)
    assert_shapes_close(twice, once, atol=1e-12)


@given(shapes(), axes, angles, st.sampled_from(["center", "group", (0.1, -0.2, 0.3)]))
def test_rotate_then_inverse_is_identity(shape, axis, degrees, pivot):
    there = RotateOp(parts="*", axis=axis, degrees=degrees, pivot=pivot).apply(shape, CTX)
    back = RotateOp(parts="*", axis=axis, degrees=-degrees, pivot=pivot).apply(there, CTX)
    assert_shapes_close(back, shape, atol=1e-9)


def test_rotate_about_pivot_and_by_quaternion():
    shape = small_chair()
    rotated = RotateOp(parts=2, axis=(0, 1, 0), degrees=90, pivot=(0, 0, 0)).apply(shape, CTX)
    np.testing.assert_allclose(rotated[2].g.center, [0.2, -0.25, 0.2], atol=1e-12)  # (-0.2, ., 0.2) about y
    q = RotateOp(parts=2, quaternion=(np.cos(np.pi / 4), 0, np.sin(np.pi / 4), 0), pivot=(0, 0, 0)).apply(shape, CTX)
    assert_shapes_close(q, rotated, atol=1e-12)
    group = RotateOp(parts="leg", axis=(0, 1, 0), degrees=180, pivot="group").apply(shape, CTX)
    np.testing.assert_allclose(group[2].g.center, shape[3].g.center, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"axis": (0, 0, 1), "degrees": float("nan")}, "degrees: must be finite"),
        ({"axis": (0, 0, 0), "degrees": 10}, "axis: must not be all zeros"),
        ({"degrees": 10}, "exactly one of axis"),
        ({"axis": (1, 0, 0), "quaternion": (1, 0, 0, 0)}, "exactly one of axis"),
        ({"quaternion": (1, 0, float("inf"), 0)}, "quaternion: expected 4 finite"),
        ({"axis": (1, 0, 0), "degrees": 5, "pivot": "corner"}, "pivot: expected"),
    ],
)
def test_rotate_validates_in_constructor(kwargs, message):
    with pytest.raises(InvalidValueError, match=message):
        RotateOp(parts=0, **kwargs)


@given(shapes(), factors)
def test_part_frame_scale_then_inverse_is_identity(shape, f):
    there = ScaleOp(parts="*", factors=f, frame="part").apply(shape, CTX)
    back = ScaleOp(parts="*", factors=tuple(1 / np.asarray(f)), frame="part").apply(there, CTX)
    assert_shapes_close(back, shape, atol=1e-12)


@given(shapes(), factors)
def test_world_frame_scale_then_inverse_restores_the_gaussian(shape, f):
    # The principal axes are re-derived after an anisotropic world scale, so where two
    # radii coincide the axes may come back turned within their plane; the Gaussian
    # (mean and covariance) itself must come back exactly.
    there = ScaleOp(parts="*", factors=f).apply(shape, CTX)
    back = ScaleOp(parts="*", factors=tuple(1 / np.asarray(f))).apply(there, CTX)
    for a, b in zip(back.parts, shape.parts, strict=True):
        np.testing.assert_allclose(a.g.center, b.g.center, atol=1e-12)
        np.testing.assert_allclose(a.g.covariance, b.g.covariance, atol=1e-12)


def test_world_scale_keeps_distinct_axes_in_order():
    from splice_core import Gaussian, Part, PartShape
    from splice_core.geometry import axis_angle_to_matrix

    g = Gaussian(center=(0, 0, 0), radii=(0.05, 0.1, 0.2), rotation=axis_angle_to_matrix(np.array([1, 2, 3.0]), 0.4))
    shape = PartShape(parts=[Part(z=[0.0], g=g)])
    back = ScaleOp(parts=0, factors=(1 / 1.3, 1 / 0.8, 1)).apply(
        ScaleOp(parts=0, factors=(1.3, 0.8, 1)).apply(shape, CTX), CTX
    )
    np.testing.assert_allclose(back[0].g.rotation, g.rotation, atol=1e-9)
    np.testing.assert_allclose(back[0].g.radii, g.radii, atol=1e-12)


@given(shapes(), factors)
def test_world_scale_scales_the_covariance(shape, f):
    scaled = ScaleOp(parts="*", factors=f).apply(shape, CTX)
    s = np.diag(f)
    for before, after in zip(shape.parts, scaled.parts, strict=True):
        np.testing.assert_allclose(after.g.covariance, s @ before.g.covariance @ s, atol=1e-10)
        assert is_rotation_matrix(after.g.rotation)


def test_scale_axis_aligned_part_and_pivot():
    shape = small_chair()
    tall = ScaleOp(parts="leg", factors=(1, 2, 1)).apply(shape, CTX)
    np.testing.assert_allclose(tall[2].g.radii, shape[2].g.radii * [1, 2, 1])
    np.testing.assert_array_equal(tall[2].g.rotation, np.eye(3))
    about_origin = ScaleOp(parts=2, factors=2.0, pivot=(0, 0, 0)).apply(shape, CTX)
    np.testing.assert_allclose(about_origin[2].g.center, 2 * shape[2].g.center)
    for bad, message in [((1, 0, 1), "must be positive"), ((1, np.nan, 1), "finite"), ((1, 2), "1 or 3")]:
        with pytest.raises(InvalidValueError, match=message):
            ScaleOp(parts=0, factors=bad)
    with pytest.raises(InvalidValueError, match="frame='part'"):
        ScaleOp(parts=0, factors=2, frame="part", pivot="group")


@given(shapes(), vectors)
def test_copy_then_delete_copy_restores_shape(shape, offset):
    copied = CopyOp(parts="*", offset=offset).apply(shape, CTX)
    assert len(copied) == 2 * len(shape)
    restored = DeleteOp(parts=list(range(len(shape), 2 * len(shape)))).apply(copied, CTX).compact()
    assert restored == shape.compact()


def test_copy_appends_and_keeps_label():
    shape = small_chair()
    copied = CopyOp(parts=0, offset=(0, -0.2, 0)).apply(shape, CTX)
    assert copied[-1].label == "seat" and np.array_equal(copied[-1].z, shape[0].z)
    np.testing.assert_allclose(copied[-1].g.center, [0, -0.2, 0])


def test_delete_marks_invalid_and_keeps_indices():
    shape = small_chair()
    deleted = DeleteOp(parts="leg").apply(shape, CTX)
    assert [p.valid for p in deleted] == [True, True, False, False]
    assert len(deleted) == 4


def test_mix_appends_replaces_and_fits():
    shape, donor = small_chair(), MoveOp(parts="*", offset=(1, 0, 0)).apply(small_chair(), CTX)
    ctx = OpContext(shapes={"donor": donor})
    appended = MixOp(source="donor", take="back").apply(shape, ctx)
    assert len(appended) == 5 and appended[-1].g == donor[1].g
    swapped = MixOp(source="donor", take=1, replace=0, fit="center").apply(shape, ctx)
    np.testing.assert_allclose(swapped[0].g.center, shape[0].g.center)
    np.testing.assert_array_equal(swapped[0].z, donor[1].z)
    boxed = MixOp(source="donor", take=1, replace=0).apply(shape, ctx)  # auto -> box
    np.testing.assert_allclose(np.diag(boxed[0].g.covariance), np.diag(shape[0].g.covariance), rtol=1e-9)
    broadcast = MixOp(source="donor", take=2, replace="leg", fit="center").apply(shape, ctx)
    assert all(np.array_equal(broadcast[i].z, donor[2].z) for i in (2, 3))
    with pytest.raises(InvalidValueError, match="took 2 parts but 1 to replace"):
        MixOp(source="donor", take="leg", replace=0).apply(shape, ctx)
    with pytest.raises(InvalidValueError, match="no reference shape named 'missing'"):
        MixOp(source="missing", take=0).apply(shape, ctx)
    with pytest.raises(InvalidValueError, match="needs parts to replace"):
        MixOp(source="donor", take=0, fit="box")


@given(shapes())
def test_ops_do_not_mutate_their_input(shape):
    before = [p.g.pack().copy() for p in shape]
    for op in (MoveOp(parts="*", offset=(1, 2, 3)), ScaleOp(parts="*", factors=2), DeleteOp(parts=0)):
        op.apply(shape, CTX)
    assert all(np.array_equal(a, p.g.pack()) for a, p in zip(before, shape, strict=True))


@pytest.mark.parametrize(
    "op",
    [
        MoveOp(parts=["leg", 0], offset=(0, 1, 0)),
        ScaleOp(parts=1, factors=(1, 2, 3)),
        RotateOp(parts="*", axis=(0, 1, 0), degrees=30, pivot=(0, 0, 1)),
        MixOp(source="x", take="leg", replace=[2, 3]),
    ],
)
def test_params_round_trip_through_json_data(op):
    import json

    assert type(op).from_params(json.loads(json.dumps(op.params()))) == op


def test_unknown_parameter_is_rejected():
    with pytest.raises(InvalidValueError, match=r"unknown parameter\(s\) of op 'move': \['ofset'\]"):
        MoveOp.from_params({"parts": 0, "ofset": (1, 0, 0)})
    with pytest.raises(InvalidValueError, match="missing"):
        MoveOp.from_params({"parts": 0})


@pytest.mark.parametrize(
    ("op", "params", "message"),
    [
        ("move", {"parts": 0, "offset": (1e300, 0, 0)}, "within ±100"),
        ("scale", {"parts": 0, "factors": 1e-9}, r"\[0.001, 1000\]"),
        ("scale", {"parts": 0, "factors": (1, 1, 1e6)}, r"\[0.001, 1000\]"),
        ("rotate", {"parts": 0, "axis": (0, 1, 0), "degrees": 10, "pivot": (0, 1e9, 0)}, "within ±100"),
        ("copy", {"parts": 0, "offset": (0, -500, 0)}, "within ±100"),
    ],
)
def test_insane_amounts_are_clear_errors_and_the_shape_survives(op, params, message):
    from splice_core import Editor
    from splice_core.samples import geometric_chair

    editor = Editor(geometric_chair(dim_z=4))
    before = editor.shape
    with pytest.raises(InvalidValueError, match=message):
        editor.apply(op, **params)
    assert editor.shape is before and editor.history.entries == ()
