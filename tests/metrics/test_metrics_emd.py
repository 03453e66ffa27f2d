import numpy as np
import pytest

from splice_neural.metrics import emd, emd_x1000, subsample


def _cloud(n, seed=0):
    return np.random.default_rng(seed).normal(size=(n, 3))


def test_permutation_is_zero():
    a = _cloud(64)
    perm = np.random.default_rng(1).permutation(64)
    assert emd(a, a[perm], n_points=None) == pytest.approx(0.0, abs=1e-12)
    assert emd(a, a[perm], n_points=64) == pytest.approx(0.0, abs=1e-12)


def test_shift_is_d_times_1000():
    a = _cloud(50)
    v = np.array([0.3, -0.4, 0.0])  # |v| = 0.5; for any translation, identity is optimal
    assert emd_x1000(a, a + v, n_points=None) == pytest.approx(500.0)


def test_two_pairs_hand_computed():
    a = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    b = np.array([[10.0, 1, 0], [0.0, 2, 0]])  # optimal: a0-b1 (2), a1-b0 (1)
    assert emd(a, b, n_points=None) == pytest.approx(1.5)


def test_subsampling_is_deterministic_and_seeded():
    a, b = _cloud(300, 0), _cloud(300, 1)
    assert emd(a, b, n_points=100, seed=3) == emd(a, b, n_points=100, seed=3)
    assert emd(a, b, n_points=100, seed=3) != emd(a, b, n_points=100, seed=4)
    s = subsample(a, 100, np.random.default_rng(0))
    assert s.shape == (100, 3)
    assert len(np.unique(s, axis=0)) == 100


def test_size_errors():
    with pytest.raises(ValueError):
        emd(_cloud(10), _cloud(11), n_points=None)
    with pytest.raises(ValueError):
        emd(_cloud(10), _cloud(100), n_points=20)
