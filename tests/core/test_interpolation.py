"""Latent and pose interpolation: slerp, one part towards another, whole shapes by label."""

from __future__ import annotations

import attrs
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from splice_core import InvalidValueError, OpContext, SpliceError
from splice_core.geometry import axis_angle_to_matrix, matrix_to_quaternion, quaternion_to_matrix, slerp_quaternion
from splice_core.interpolation import (
    FADE_AT,
    interpolate_gaussian,
    interpolate_part,
    interpolate_shapes,
    interpolation_steps,
    match_parts_by_label,
)
from splice_ops import DeleteOp, MoveOp
from tests.strategies import box_part, gaussians, parts, small_chair

fractions = st.floats(0, 1, allow_nan=False)


def test_slerp_turns_about_one_axis_at_constant_speed():
    start = np.eye(3)
    end = axis_angle_to_matrix(np.array([0.0, 1.0, 0.0]), np.deg2rad(120))
    for t in (0.25, 0.5, 0.75):
        q = slerp_quaternion(matrix_to_quaternion(start), matrix_to_quaternion(end), t)
        expected = axis_angle_to_matrix(np.array([0.0, 1.0, 0.0]), np.deg2rad(120 * t))
        np.testing.assert_allclose(quaternion_to_matrix(q), expected, atol=1e-12)


def test_slerp_takes_the_shorter_arc():
    # -q is the same rotation as q: a 350° turn is a -10° one.
    end = matrix_to_quaternion(axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), np.deg2rad(350)))
    half = quaternion_to_matrix(slerp_quaternion(np.array([1.0, 0, 0, 0]), -end, 0.5))
    np.testing.assert_allclose(half, axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), np.deg2rad(-5)), atol=1e-12)


@given(gaussians(), gaussians())
def test_gaussian_ends_are_exact(a, b):
    assert interpolate_gaussian(a, b, 0.0) is a and interpolate_gaussian(a, b, 1.0) is b


@given(parts(), parts(), fractions)
def test_part_interpolation_is_symmetric(a, b, t):
    # t of the way from a to b is 1 - t of the way from b to a (the "inverse" edit).
    there = interpolate_part(a, b, t, pose=True)
    back = interpolate_part(b, a, 1.0 - t, pose=True)
    np.testing.assert_allclose(there.z, back.z, atol=1e-5)
    np.testing.assert_allclose(there.g.center, back.g.center, atol=1e-12)
    np.testing.assert_allclose(there.g.radii, back.g.radii, atol=1e-12)
    np.testing.assert_allclose(there.g.rotation, back.g.rotation, atol=1e-9)


@given(parts(), parts(), fractions, fractions)
def test_part_interpolation_composes_along_the_path(a, b, s, t):
    # s of the way, then t of the rest, is 1 - (1 - s)(1 - t) of the way.
    twice = interpolate_part(interpolate_part(a, b, s, pose=True), b, t, pose=True)
    once = interpolate_part(a, b, 1.0 - (1.0 - s) * (1.0 - t), pose=True)
    np.testing.assert_allclose(twice.z, once.z, atol=1e-5)
    np.testing.assert_allclose(twice.g.center, once.g.center, atol=1e-9)
    np.testing.assert_allclose(twice.g.radii, once.g.radii, atol=1e-9)
    np.testing.assert_allclose(twice.g.rotation, once.g.rotation, atol=1e-6)


def test_part_ends_and_what_is_kept():
    a, b = box_part((0, 0, 0), (0.2, 0.2, 0.2), "seat", 0), box_part((0.1, 0, 0), (0.4, 0.2, 0.2), "top", 1)
    a = attrs.evolve(a, name="Seat.001", source="mine")
    assert interpolate_part(a, b, 0.0) is a
    full = interpolate_part(a, b, 1.0)
    assert np.array_equal(full.z, b.z) and full.g == a.g  # code only, by default
    assert (full.label, full.name, full.source) == ("seat", "Seat.001", "mine")
    posed = interpolate_part(a, b, 1.0, pose=True)
    assert posed.g == b.g and np.array_equal(posed.z, b.z)
    half = interpolate_part(a, b, 0.5, pose=True)
    np.testing.assert_allclose(half.z, (a.z.astype(np.float64) + b.z) / 2, rtol=1e-6)
    np.testing.assert_allclose(half.g.center, [0.05, 0, 0])


@pytest.mark.parametrize("t", [-0.1, 1.5, float("nan"), float("inf"), "half", None, True])
def test_bad_fractions_are_clear_errors(t):
    a = box_part((0, 0, 0), (0.2, 0.2, 0.2))
    with pytest.raises(InvalidValueError, match="t: "):
        interpolate_part(a, a, t)


def test_latent_sizes_must_match():
    a = box_part((0, 0, 0), (0.2, 0.2, 0.2))
    with pytest.raises(InvalidValueError, match="latent sizes differ"):
        interpolate_part(a, attrs.evolve(a, z=np.zeros(7)), 0.5)


def two_chairs():
    """The small chair, and one with its legs lower, an extra third leg, a deleted back and an arm."""
    a = small_chair()
    b = MoveOp(parts="leg", offset=(0, -0.1, 0)).apply(small_chair(), OpContext())
    b = DeleteOp(parts="back").apply(b, OpContext())
    extra = [
        box_part((0, -0.25, -0.2), (0.05, 0.4, 0.05), "leg", 5),
        box_part((0.3, 0.1, 0), (0.05, 0.05, 0.4), "arm", 6),
    ]
    return a, b.append_parts(extra)


def test_parts_match_by_label_in_order():
    a, b = two_chairs()
    matching = match_parts_by_label(a, b)
    assert matching.pairs == ((0, 0), (2, 2), (3, 3)) and matching.only_a == (1,) and matching.only_b == (4, 5)


def test_whole_shape_interpolation_matches_labels_and_fades_the_rest():
    a, b = two_chairs()
    start, middle, end = (interpolate_shapes(a, b, t) for t in (0.0, 0.5, 1.0))
    assert len(start) == len(middle) == len(end) == 6  # a's four slots + b's two unmatched parts
    assert start.parts[:4] == a.parts and [p.valid for p in start] == [True] * 4 + [False] * 2
    assert [p.valid for p in middle] == [True, False, True, True, True, True]  # FADE_AT = 0.5
    assert FADE_AT == 0.5
    for i in (0, 2, 3):
        assert end[i].g == b[i].g and np.array_equal(end[i].z, b[i].z)
    np.testing.assert_allclose(middle[2].g.center, a[2].g.center + [0, -0.05, 0])
    assert end.metadata["interpolation_t"] == "1.0" and end.metadata["name"] == a.metadata["name"]


def test_steps_and_their_errors():
    a, b = two_chairs()
    steps = interpolation_steps(a, b, 4)
    assert [s.metadata["interpolation_t"] for s in steps] == ["0.0", "0.25", "0.5", "0.75", "1.0"]
    for bad in (0, -1, 2.5, True, 10_000):
        with pytest.raises(InvalidValueError, match="steps"):
            interpolation_steps(a, b, bad)
    other = small_chair().replace_parts({i: attrs.evolve(p, label="x") for i, p in enumerate(small_chair())})
    with pytest.raises(InvalidValueError, match="share no part label"):
        interpolate_shapes(a, other, 0.5)
    wide = small_chair().replace_parts({i: attrs.evolve(p, z=np.zeros(7)) for i, p in enumerate(small_chair())})
    with pytest.raises(SpliceError, match="latent sizes 4 and 7"):
        interpolate_shapes(a, wide, 0.5)
