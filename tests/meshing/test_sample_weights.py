"""The part weights kept per queried sample, the field wrapper's memory, and grid neighbours."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_neural.meshing.corner_grid import GridLogits, GridSpec
from splice_neural.meshing.grid_field import GridField
from splice_neural.meshing.incremental import neighbours
from splice_neural.meshing.sample_weights import SampleWeights, to_float16


def test_from_chunks_sorts_keeps_the_latest_row_and_pads_columns() -> None:
    chunks = [
        (np.array([5, 1]), np.array([[0.5, 0.5], [1.0, 0.0]], np.float16)),
        (np.array([5, 9]), np.array([[0.0, 0.25, 0.75], [0.1, 0.2, 0.7]], np.float16)),
    ]
    weights = SampleWeights.from_chunks(chunks, n_parts=3)
    np.testing.assert_array_equal(weights.index, [1, 5, 9])
    np.testing.assert_array_equal(weights.weights[1], np.array([0.0, 0.25, 0.75], np.float16))
    np.testing.assert_array_equal(weights.weights[0], np.array([1.0, 0.0, 0.0], np.float16))
    found, rows = weights.rows(np.array([9, 2, 1]))
    np.testing.assert_array_equal(found, [True, False, True])
    np.testing.assert_array_equal(rows[1], 0)
    column = weights.columns_sum([1, 2, 7], size=10)
    np.testing.assert_allclose(column[[1, 5, 9]], [0.0, 1.0, 0.9], atol=1e-3)
    assert column[[0, 2, 3]].sum() == 0
    assert weights.known(10).sum() == 3


def one_hot_field(points: np.ndarray):
    """Logit = x coordinate; weights: part 0 left of x = 0, part 1 right of it."""
    right = points[:, 0] > 0
    weights = np.stack([~right, right], axis=1).astype(np.float32)
    return points[:, 0].astype(np.float32), weights


def test_refresh_requeries_reused_samples_and_keeps_their_weights() -> None:
    spec = GridSpec(bounds=(-1.0, 1.0), resolution=4)
    flat = np.arange(spec.size)
    old = GridField(one_hot_field, spec, record_labels=True, record_weights=True)
    volume, _ = old(spec.points(flat))
    previous = GridLogits(
        spec=spec,
        volume=volume.reshape(spec.shape) + 10.0,  # what an older field said
        evaluated=np.ones(spec.shape, bool),
        queries=spec.size,
        labels=old.labels,
        weights=old.sample_weights(np.ones(spec.shape, bool)),
    )
    wrapper = GridField(
        one_hot_field,
        spec,
        record_labels=True,
        record_weights=True,
        previous=previous,
        stale=np.zeros(spec.shape, bool),
        track=[1],
    )
    first = wrapper(spec.points(flat[:10]))[0]
    np.testing.assert_allclose(first, previous.volume.reshape(-1)[:10])  # all reused
    assert wrapper.queried == 0
    wrapper.refresh(flat[:5])
    assert wrapper.queried == 5 and wrapper.fresh.reshape(-1)[:5].all()
    again = wrapper(spec.points(flat[:10]))[0]
    np.testing.assert_allclose(again[:5], spec.points(flat[:5])[:, 0])  # the new field now
    np.testing.assert_allclose(again[5:], previous.volume.reshape(-1)[5:10])
    wrapper.refresh(flat[:5])  # fresh samples are not asked twice
    assert wrapper.queried == 5
    evaluated = np.zeros(spec.size, bool)
    evaluated[:10] = True
    kept = wrapper.sample_weights(evaluated.reshape(spec.shape))
    np.testing.assert_array_equal(kept.index, flat[:10])
    np.testing.assert_array_equal(wrapper.tracked[:5], (spec.points(flat[:5])[:, 0] > 0).astype(np.float32))


def test_neighbours_are_each_levels_samples_one_cell_away() -> None:
    spec = GridSpec(bounds=(-1.0, 1.0), resolution=16)
    start = np.ravel_multi_index((5, 5, 5), spec.shape)
    adjacent = neighbours(spec, np.array([start]), lattice_step=1)
    assert len(adjacent) == 27
    levels = neighbours(spec, np.array([start]), lattice_step=4)
    ijk = {tuple(p) for p in np.stack(np.unravel_index(levels, spec.shape), axis=1).tolist()}
    fine = {(i, j, k) for i in (4, 5, 6) for j in (4, 5, 6) for k in (4, 5, 6)}
    middle = {(i, j, k) for i in (4, 6) for j in (4, 6) for k in (4, 6)}  # spacing 2 within 2
    coarse = {(i, j, k) for i in (4, 8) for j in (4, 8) for k in (4, 8)}  # spacing 4 within 4
    assert ijk == fine | middle | coarse
    corner = neighbours(spec, np.array([0]), lattice_step=4)
    assert corner.min() == 0 and np.all(np.stack(np.unravel_index(corner, spec.shape)) <= 4)


def listed_neighbours(spec: GridSpec, flat: np.ndarray, spacings: list[int]) -> np.ndarray:
    """The definition of :func:`neighbours`, written out: for each sample and spacing,
    the lattice points around it within one spacing on every axis."""
    steps = np.stack(np.meshgrid(*([np.arange(-1, 3)] * 3), indexing="ij"), axis=-1).reshape(-1, 3)
    ijk = np.stack(np.unravel_index(flat, spec.shape), axis=1)
    found = []
    for spacing in spacings:
        lattice = (ijk // spacing * spacing)[:, None, :] + spacing * steps[None]
        near = lattice[np.all(np.abs(lattice - ijk[:, None, :]) <= spacing, axis=2)]
        near = near[np.all((near >= 0) & (near < np.array(spec.shape)), axis=1)]
        found.append(np.ravel_multi_index(near.T, spec.shape))
    return np.unique(np.concatenate(found))


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    count=st.integers(1, 400),
    step=st.sampled_from([1, 2, 4, 8]),
    resolution=st.sampled_from([8, 16, 20]),
)
def test_the_filtered_neighbours_are_the_listed_ones(seed, count, step, resolution) -> None:
    spec = GridSpec(bounds=(-1.0, 1.0), resolution=resolution)
    rng = np.random.default_rng(seed)
    # Clustered samples too, so the bounding box is often far from the grid's edges.
    centre = rng.integers(0, spec.size)
    pool = np.arange(max(0, centre - 200), min(spec.size, centre + 200)) if seed % 2 else np.arange(spec.size)
    flat = rng.choice(pool, size=min(count, pool.size), replace=False)
    spacings = [s for s in (1, 2, 4, 8) if s <= step]
    np.testing.assert_array_equal(neighbours(spec, flat, step), listed_neighbours(spec, flat, spacings))


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.floats(0.0, 1.0, width=32),
            st.floats(0.0, 2.0**-13, width=32),  # float16's subnormal range and its edge
            st.sampled_from(
                [0.0, 2.0**-25, 2.0**-24, 1.5 * 2.0**-24, 2.5 * 2.0**-24, 2.0**-14, 65504.0, 65520.0, 1e5, 1e-40]
            ),
        ),
        min_size=1,
        max_size=64,
    )
)
def test_to_float16_is_the_numpy_cast_bit_for_bit(values):
    weights = np.asarray(values, dtype=np.float32)
    with np.errstate(over="ignore"):  # 65520 and up round to inf, as they should
        expected = weights.astype(np.float16).view(np.uint16)
    assert np.array_equal(to_float16(weights).view(np.uint16), expected)


def test_to_float16_casts_negative_and_nan_values_like_numpy():
    weights = np.array([-1e-6, 0.5, np.nan], dtype=np.float32)
    assert np.array_equal(to_float16(weights), weights.astype(np.float16), equal_nan=True)


def test_to_float16_takes_read_only_and_strided_arrays_without_a_warning():
    import warnings

    weights = np.linspace(0.0, 1e-5, 24, dtype=np.float32).reshape(4, 6)
    strided = weights[:, ::2]
    weights.flags.writeable = False
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.array_equal(to_float16(weights), weights.astype(np.float16))
        assert np.array_equal(to_float16(strided), strided.astype(np.float16))
