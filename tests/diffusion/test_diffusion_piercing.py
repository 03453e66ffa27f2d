"""A bar through a seat is refused; legs, spindles and frame bars beside it are not."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_core.gaussian import Gaussian
from splice_core.geometry import axis_angle_to_matrix
from splice_core.part import Part
from splice_core.shape import PartShape
from splice_neural.diffusion.piercing import pierces, piercing_pairs

LATENT = 8
SEAT = Gaussian(center=(0.0, 0.0, 0.0), radii=(0.14, 0.02, 0.14), rotation=np.eye(3))


def part(gaussian: Gaussian) -> Part:
    return Part(z=np.zeros(LATENT, np.float32), g=gaussian)


def bar(x: float, y: float, z: float, half_length: float = 0.12) -> Gaussian:
    """A vertical bar (long axis y) centred at (x, y, z), 1.75 σ half length ``half_length``."""
    return Gaussian(center=(x, y, z), radii=(0.015, half_length / 1.75, 0.015), rotation=np.eye(3))


def chair(*bars: Gaussian, seat: Gaussian = SEAT) -> PartShape:
    return PartShape(parts=[part(seat), *(part(b) for b in bars)])


def test_a_bar_through_the_seat_pierces_it():
    shape = chair(bar(0.05, 0.0, -0.05))
    assert pierces(shape, 0, 1)
    assert piercing_pairs(shape) == [(0, 1)]
    assert not pierces(shape, 1, 0)  # a bar is not flat: nothing pierces it


@pytest.mark.parametrize(
    "what, gaussian",
    [
        ("a leg meeting the seat from below", bar(0.1, -0.12, 0.1)),
        ("a back spindle standing on the seat", bar(0.0, 0.14, -0.2)),
        ("a bar reaching just through (less than its stick-out)", bar(0.0, -0.08, 0.0)),
        ("a frame bar passing outside the seat's edge", bar(0.24, 0.0, 0.0)),
        ("a bar lying in the seat's plane", Gaussian(center=(0, 0, 0), radii=(0.1, 0.01, 0.01), rotation=np.eye(3))),
    ],
)
def test_parts_that_meet_a_seat_without_piercing_it(what, gaussian):
    assert piercing_pairs(chair(gaussian)) == [], what


def test_the_test_is_the_same_in_any_frame():
    """Rotating and moving the whole shape changes nothing (the test uses each part's own axes)."""
    rotation = axis_angle_to_matrix(np.array([0.3, -0.8, 0.5]) / np.linalg.norm([0.3, -0.8, 0.5]), 1.1)
    offset = np.array([0.05, -0.1, 0.02])

    def moved(g: Gaussian) -> Gaussian:
        return Gaussian(center=rotation @ np.asarray(g.center) + offset, radii=g.radii, rotation=rotation @ g.rotation)

    through, beside = bar(0.05, 0.0, -0.05), bar(0.1, -0.12, 0.1)
    assert piercing_pairs(chair(moved(through), moved(beside), seat=moved(SEAT))) == [(0, 1)]


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.floats(0.0, 0.05))
def test_a_bar_ending_at_the_seat_never_pierces(x, z, gap):
    """Any vertical bar whose lower end is at or above the seat's bottom face stays out."""
    half_length = 0.12
    bottom = -1.75 * 0.02  # the seat's lower face
    shape = chair(bar(x, bottom + gap + half_length, z, half_length))
    assert piercing_pairs(shape) == []


def test_the_well_formed_check_refuses_a_pierced_shape_before_decoding():
    from splice_neural.diffusion import WellFormedCheck

    class NoDecoding:
        def field(self, *args, **kwargs):
            raise AssertionError("a pierced shape is refused before it is decoded")

    legs = [bar(sx * 0.1, -0.12, sz * 0.1) for sx in (-1, 1) for sz in (-1, 1)]
    pierced = chair(*legs, bar(0.0, 0.0, 0.0))
    assert not WellFormedCheck(NoDecoding(), resolution=24)(pierced)
