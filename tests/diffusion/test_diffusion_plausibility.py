import numpy as np

from splice_neural.diffusion.plausibility import part_residuals, plausible_parts


def test_residuals_are_one_per_valid_part_and_seeded(model, chairs):
    shape = chairs[1]
    first = part_residuals(model, shape, seed=3)
    assert first.shape == (shape.n_valid,) and np.all(np.isfinite(first)) and np.all(first >= 0)
    assert np.array_equal(part_residuals(model, shape, seed=3), first)
    assert not np.array_equal(part_residuals(model, shape, seed=4), first)


def test_the_threshold_splits_the_parts(model, chairs):
    shape = chairs[1]
    residuals = part_residuals(model, shape)
    middle = float(np.median(residuals))
    assert plausible_parts(model, shape, threshold=float("inf")) == tuple(shape.valid_indices)
    assert plausible_parts(model, shape, threshold=-1.0) == ()
    kept = plausible_parts(model, shape, threshold=middle)
    assert kept == tuple(i for i, r in zip(shape.valid_indices, residuals, strict=True) if r <= middle)
