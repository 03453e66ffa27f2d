import numpy as np
import pytest

from splice_apps.server.gizmo import SCALE_LIMITS, gizmo_edit
from splice_core import InvalidValueError


def test_translate_is_one_move():
    edit = gizmo_edit("translate", 2, {"offset": [0.1, 0, -0.2]})
    assert edit == ("move", {"parts": [2], "offset": [0.1, 0.0, -0.2]})


def test_rotate_normalises_the_quaternion_and_turns_about_the_part_centre():
    half = np.deg2rad(30) / 2
    op, params = gizmo_edit("rotate", 1, {"quaternion": [-2 * np.cos(half), -2 * np.sin(half), 0, 0]})
    assert op == "rotate" and params["pivot"] == "center" and params["parts"] == [1]
    np.testing.assert_allclose(params["quaternion"], [np.cos(half), np.sin(half), 0, 0])


def test_scale_works_in_the_part_frame_and_clamps():
    op, params = gizmo_edit("scale", 0, {"factors": [2.0, -1.0, 1000.0]})
    assert op == "scale" and params["frame"] == "part"
    assert params["factors"] == [2.0, SCALE_LIMITS[0], SCALE_LIMITS[1]]


@pytest.mark.parametrize(
    ("mode", "delta"),
    [("translate", {"offset": [0, 0, 0]}), ("rotate", {"quaternion": [1, 0, 0, 0]}), ("scale", {"factors": [1, 1, 1]})],
)
def test_a_drag_that_changes_nothing_is_no_edit(mode, delta):
    assert gizmo_edit(mode, 0, delta) is None


@pytest.mark.parametrize(
    ("mode", "part", "delta"),
    [
        ("fly", 0, {"offset": [1, 0, 0]}),
        ("translate", 0, {}),
        ("translate", 0, {"offset": [1, 0]}),
        ("translate", 0, {"offset": [float("nan"), 0, 0]}),
        ("rotate", 0, {"quaternion": [0, 0, 0, 0]}),
        ("translate", True, {"offset": [1, 0, 0]}),
        ("translate", "0", {"offset": [1, 0, 0]}),
    ],
)
def test_bad_drags_are_refused(mode, part, delta):
    with pytest.raises(InvalidValueError):
        gizmo_edit(mode, part, delta)
