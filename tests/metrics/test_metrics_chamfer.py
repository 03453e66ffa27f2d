import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from splice_neural.metrics import chamfer_distance, chamfer_distance_x1000, nearest_distances


def test_two_single_points():
    a = np.array([[0.0, 0.0, 0.0]])
    b = np.array([[3.0, 4.0, 0.0]])
    # 25 in each direction, summed.
    assert chamfer_distance(a, b) == pytest.approx(50.0)
    assert chamfer_distance_x1000(a, b) == pytest.approx(50000.0)


def test_shifted_grid_is_two_d_squared():
    g = np.stack(np.meshgrid(*[np.arange(4.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    offset = np.array([0.06, 0.0, 0.08])  # |d| = 0.1, far below half the spacing
    d2 = float(offset @ offset)
    assert chamfer_distance_x1000(g, g + offset) == pytest.approx(2 * d2 * 1000)


def test_different_sizes_hand_computed():
    a = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    b = np.array([[0.0, 0, 0]])
    # a->b: (0 + 1) / 2, b->a: 0.
    assert chamfer_distance(a, b) == pytest.approx(0.5)
    np.testing.assert_allclose(nearest_distances(a, b), [0.0, 1.0])


def test_rejects_bad_shapes():
    with pytest.raises(ValueError):
        chamfer_distance(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError):
        chamfer_distance(np.zeros((0, 3)), np.zeros((3, 3)))


_coords = st.floats(-10, 10, allow_nan=False, allow_infinity=False, width=64)
_cloud = st.integers(1, 40).flatmap(lambda n: arrays(np.float64, (n, 3), elements=_coords))


@settings(max_examples=60, deadline=None)
@given(_cloud, _cloud)
def test_symmetric_nonnegative_zero_on_identical(a, b):
    ab = chamfer_distance(a, b)
    assert ab >= 0.0
    assert ab == pytest.approx(chamfer_distance(b, a), rel=1e-12, abs=1e-12)
    assert chamfer_distance(a, a) == 0.0
    assert chamfer_distance(a, a[::-1]) == 0.0
