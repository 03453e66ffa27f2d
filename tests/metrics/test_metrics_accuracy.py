import numpy as np
import pytest

from splice_neural.metrics import accuracy, accuracy_x1000


def test_percentile_of_known_distances():
    gt = np.zeros((1, 3))
    pred = np.zeros((11, 3))
    pred[:, 0] = np.arange(11.0)  # distances 0, 1, ..., 10
    assert accuracy(pred, gt) == pytest.approx(9.0)
    assert accuracy(pred, gt, percentile=50) == pytest.approx(5.0)
    # linear interpolation: 95th percentile of 0..10 is 9.5
    assert accuracy(pred, gt, percentile=95) == pytest.approx(9.5)


def test_is_one_directional_and_scaled():
    gt = np.array([[0.0, 0, 0], [100.0, 0, 0]])  # far gt point not covered by pred
    pred = np.array([[0.001, 0, 0]] * 10)
    assert accuracy_x1000(pred, gt) == pytest.approx(1.0)
    assert accuracy(gt, pred) > 80


def test_bad_percentile():
    with pytest.raises(ValueError):
        accuracy(np.zeros((2, 3)), np.zeros((2, 3)), percentile=101)
