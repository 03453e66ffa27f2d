"""The libigl winding engine: picked when importable, refused clearly when missing, same answers."""

from __future__ import annotations

import numpy as np
import pytest
from splice_data_testlib import box

from splice_core.errors import InvalidValueError, MissingDependencyError
from splice_neural.data import winding_igl
from splice_neural.data.occupancy import winding_occupancy
from splice_neural.data.winding import winding_numbers_exact
from splice_neural.data.winding_igl import igl_available, resolve_engine


def _open_soup():
    """Two interpenetrating boxes, one with a face missing: an open, self-intersecting soup."""
    v0, f0 = box((-0.4, -0.4, -0.4), (0.0, 0.4, 0.4))
    v1, f1 = box((-0.2, -0.25, -0.2), (0.35, 0.15, 0.3))
    return np.concatenate([v0, v1]), np.concatenate([f0[2:], f1 + 8])


def test_engine_names_resolve(monkeypatch):
    assert resolve_engine("numpy") == "numpy"
    assert resolve_engine("auto") == ("igl" if igl_available() else "numpy")
    with pytest.raises(InvalidValueError, match="winding engine"):
        resolve_engine("fast")
    monkeypatch.setattr(winding_igl, "igl_available", lambda: False)
    assert resolve_engine("auto") == "numpy"
    with pytest.raises(MissingDependencyError, match="pip install libigl"):
        resolve_engine("igl")


def test_igl_matches_the_exact_winding_number():
    pytest.importorskip("igl")
    v, f = _open_soup()
    points = np.random.default_rng(0).uniform(-0.6, 0.6, (300, 3))
    exact = winding_numbers_exact(v, f, points)
    np.testing.assert_allclose(winding_igl.igl_winding_numbers_exact(v, f, points), exact, atol=1e-9)
    assert np.abs(winding_igl.igl_winding_numbers(v, f, points) - exact).max() < 0.02


def test_both_engines_give_the_same_occupancy():
    pytest.importorskip("igl")
    v, f = _open_soup()
    bounds = np.array([[-0.5] * 3, [0.5] * 3])
    ours, _ = winding_occupancy(v, f, bounds, 24, engine="numpy")
    theirs, _ = winding_occupancy(v, f, bounds, 24, engine="igl")
    assert ours.sum() > 1000
    assert np.mean(ours == theirs) >= 0.999
