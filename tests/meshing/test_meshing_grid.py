"""Grid conventions, batched evaluation and dense sampling."""

from __future__ import annotations

import numpy as np
import pytest

from splice_neural.meshing.corner_grid import GridSpec, as_bounds, dense_logits
from splice_neural.meshing.field import evaluate_field


def linear_field(points: np.ndarray) -> tuple[np.ndarray, None]:
    return (points @ np.array([1.0, -2.0, 0.5])).astype(np.float32), None


def test_grid_spec_corners_span_bounds() -> None:
    spec = GridSpec(bounds=(-0.5, 0.5), resolution=4)
    assert spec.shape == (5, 5, 5)
    np.testing.assert_allclose(spec.spacing, [0.25] * 3)
    pts = spec.points(np.array([0, spec.size - 1, 1]))
    np.testing.assert_allclose(pts, [[-0.5] * 3, [0.5] * 3, [-0.5, -0.5, -0.25]])


def test_dense_matches_field_and_counts_queries() -> None:
    grid = dense_logits(linear_field, 8, bounds=[[-1, 0, 0], [1, 2, 1]], batch_size=37)
    assert grid.queries == 9**3 and grid.volume.shape == (9, 9, 9) and grid.volume.dtype == np.float32
    i, j, k = 3, 7, 2
    x = np.array([-1 + i * 0.25, j * 0.25, k * 0.125])
    assert grid.volume[i, j, k] == pytest.approx(linear_field(x[None])[0][0], abs=1e-6)
    assert grid.evaluated.all()


def test_evaluate_field_batches_and_keeps_weights() -> None:
    calls: list[int] = []

    def field(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        calls.append(len(points))
        assert points.dtype == np.float32
        return points[:, 0], np.stack([points[:, 0], -points[:, 0]], axis=1)

    pts = np.random.default_rng(0).normal(size=(10, 3))
    out = evaluate_field(field, pts, batch_size=4, want_weights=True)
    assert calls == [4, 4, 2]
    assert out.part_weights is not None and out.part_weights.shape == (10, 2)
    np.testing.assert_allclose(out.logits, pts[:, 0], rtol=1e-6)


@pytest.mark.parametrize(
    "field, message",
    [
        (lambda p: (np.zeros(len(p) + 1), None), "shape"),
        (lambda p: (np.full(len(p), np.nan), None), "non-finite"),
        (lambda p: (np.zeros(len(p)), np.zeros(len(p))), "part weights"),
    ],
)
def test_evaluate_field_rejects_bad_output(field, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        evaluate_field(field, np.zeros((3, 3)))


@pytest.mark.parametrize("bounds", [(0.5, -0.5), [[0, 0], [1, 1]], (0.0, np.inf)])
def test_bad_bounds_raise(bounds) -> None:
    with pytest.raises(ValueError, match="bounds"):
        as_bounds(bounds)
