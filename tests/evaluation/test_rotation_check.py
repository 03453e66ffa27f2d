"""The rotation check: an exact decoder scores ~0°, a decoder that ignores rotations scores ~the angle."""

import numpy as np
import pytest

from splice_backends.proxy import GaussianBoxBackend
from splice_core.gaussian import Gaussian
from splice_core.samples import geometric_chair
from splice_neural.rotation_check import axis_error_degrees, defined_axes, principal_axes, rotation_errors, summarize


class _IgnoresRotations:
    """Draws every part with the rotation it had in ``original``: a decoder that cannot turn parts."""

    name = "ignores-rotations"
    attention_is_local = True

    def __init__(self, original):
        self.original = original
        self.inner = GaussianBoxBackend()

    def field(self, shape, with_attention=True):
        frozen = shape.replace_parts(
            {
                i: shape[i].with_pose(
                    Gaussian(center=shape[i].g.center, radii=shape[i].g.radii, rotation=self.original[i].g.rotation)
                )
                for i in range(len(shape))
            }
        )
        return self.inner.field(frozen, with_attention)


def test_principal_axes_and_defined_axes():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(4000, 3)) * np.array([0.3, 0.1, 0.02])
    axes, variances = principal_axes(points)
    assert variances[0] > variances[1] > variances[2]
    assert abs(axes[0, 0]) > 0.99 and abs(axes[2, 2]) > 0.99
    assert defined_axes(variances) == [0, 1, 2]
    assert defined_axes(np.array([1.0, 0.9, 0.01])) == [2]  # a slab: only its normal
    assert axis_error_degrees(np.eye(3), -np.eye(3), [0, 1, 2]) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("label", ["back", "leg"])
def test_exact_decoder_turns_parts_and_a_frozen_one_does_not(label):
    shape = geometric_chair()
    part = shape.labels.index(label)
    exact = rotation_errors(GaussianBoxBackend(), shape, part, angles=(30.0, 90.0), axes=("x", "z"), resolution=40)
    frozen = rotation_errors(_IgnoresRotations(shape), shape, part, angles=(30.0, 90.0), axes=("x", "z"), resolution=40)
    assert exact["defined_axes"] and exact["voxels"] >= 20
    assert max(exact["errors"].values()) < 6.0, exact
    # a turn about x tilts both the back's normal and the leg's long axis: the frozen decoder misses it
    assert frozen["errors"]["x30"] > 20.0 and frozen["errors"]["x90"] > 60.0, frozen
    assert summarize([exact])["30"] < 6.0 and summarize([frozen])["90"] > 40.0


class _BallsAfterRotation(_IgnoresRotations):
    """Turns a rotated part into a ball (equal radii): its axes are gone after the edit."""

    def field(self, shape, with_attention=True):
        balls = {
            i: shape[i].with_pose(
                Gaussian(center=shape[i].g.center, radii=np.full(3, shape[i].g.radii.mean()), rotation=np.eye(3))
            )
            for i in range(len(shape))
            if not np.allclose(shape[i].g.rotation, self.original[i].g.rotation)
        }
        return self.inner.field(shape.replace_parts(balls) if balls else shape, with_attention)


def test_an_axis_the_part_no_longer_defines_after_the_turn_is_not_scored():
    shape = geometric_chair()
    part = shape.labels.index("back")
    row = rotation_errors(_BallsAfterRotation(shape), shape, part, angles=(30.0,), axes=("x", "z"), resolution=40)
    assert row["defined_axes"]
    assert row["undefined_after"] == ["x30", "z30"] and all(np.isnan(v) for v in row["errors"].values())
    assert summarize([row])["30_measured"] == 0
