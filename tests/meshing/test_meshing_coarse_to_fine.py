"""Coarse-to-fine sampling agrees with dense sampling, keeps thin parts, saves queries."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from splice_neural.meshing.analytic import Box, Cylinder, Sphere, union_of
from splice_neural.meshing.coarse_to_fine import (
    DEFAULT_COARSE_RESOLUTION,
    active_cells,
    cell_samples,
    cell_slope,
    coarse_start,
    coarse_to_fine_logits,
    surface_exits,
    upsample_trilinear,
)
from splice_neural.meshing.corner_grid import dense_logits

LO = -0.55
#: A fine voxel at 128 cells over [-0.55, 0.55].
H128 = 1.1 / 128


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.count_nonzero(a & b) / max(1, np.count_nonzero(a | b)))


def sphere(width: float):
    return union_of([Sphere(center=(0.03, -0.02, 0.01), radius=0.4)], width=width)


def boxes(width: float):
    return union_of(
        [
            Box(center=(0.0, 0.0, 0.0), half_extents=(0.3, 0.04, 0.3)),
            Box(center=(-0.2, 0.25, -0.25), half_extents=(0.05, 0.2, 0.03)),
            Box(center=(0.25, -0.3, 0.2), half_extents=(0.03, 0.18, 0.03)),
        ],
        width=width,
    )


def thin_legs(width: float):
    """Six free-standing vertical cylinders of radius 1.5 fine voxels (at 128), their
    axes placed at awkward offsets from the 32-cell coarse grid (offsets in fine voxels;
    (2, 2) is the centre of a coarse cell, the farthest from every coarse sample)."""
    offsets = [(2.0, 2.0), (2.0, 1.0), (1.5, 2.5), (3.2, 0.7), (0.5, 2.0), (2.6, 3.4)]
    cells = [(10, 10), (22, 10), (10, 22), (22, 22), (16, 16), (16, 8)]
    legs = [
        Cylinder(
            center=(LO + (4 * cx + ox) * H128, 0.0, LO + (4 * cz + oz) * H128),
            radius=1.5 * H128,
            half_height=0.4,
        )
        for (cx, cz), (ox, oz) in zip(cells, offsets, strict=True)
    ]
    return union_of(legs, width=width)


def test_upsample_is_exact_for_trilinear_functions() -> None:
    i, j, k = np.meshgrid(*(np.arange(5.0),) * 3, indexing="ij")
    coarse = (1 + i) * (2 - j) * (0.5 + k)
    fine = upsample_trilinear(coarse.astype(np.float32))
    fi, fj, fk = np.meshgrid(*(np.arange(9.0) / 2,) * 3, indexing="ij")
    np.testing.assert_allclose(fine, (1 + fi) * (2 - fj) * (0.5 + fk), rtol=1e-6)


def test_active_cells_band_and_cell_samples() -> None:
    volume = np.full((3, 3, 3), -10.0)
    volume[2, 2, 2] = -3.0
    assert not active_cells(volume, 0.0, 0.0).any()
    active = active_cells(volume, 0.0, 4.0)
    assert active.sum() == 1 and active[1, 1, 1]
    samples = cell_samples(active)
    assert samples.shape == (5, 5, 5) and samples.sum() == 27 and samples[2:5, 2:5, 2:5].all()


@pytest.mark.parametrize("resolution", [64, 128])
@pytest.mark.parametrize("make_field", [sphere, boxes], ids=["sphere", "boxes"])
def test_matches_dense(make_field, resolution: int) -> None:
    field = make_field(width=H128)
    dense = dense_logits(field, resolution)
    fine = coarse_to_fine_logits(field, resolution)
    assert fine.volume.shape == dense.volume.shape
    assert iou(fine.volume > 0, dense.volume > 0) >= 0.995
    # Queried samples hold exactly the field's values.
    np.testing.assert_array_equal(fine.volume[fine.evaluated], dense.volume[fine.evaluated])
    assert fine.queries == np.count_nonzero(fine.evaluated)


def test_far_fewer_queries_than_dense_for_a_sphere() -> None:
    field = sphere(width=H128)
    fine = coarse_to_fine_logits(field, 128)
    assert fine.queries / 129**3 < 0.3


@pytest.fixture(scope="module")
def dense_legs_inside() -> np.ndarray:
    """Inside set of the legs, sampled densely at 128 (the sign of ``-sdf / width`` and so
    this set do not depend on ``width``)."""
    inside = dense_logits(thin_legs(width=H128), 128).volume > 0
    assert ndimage.label(inside)[1] == 6
    return inside


@pytest.mark.parametrize("width_voxels", [1.0, 0.5])
def test_thin_legs_are_kept(dense_legs_inside: np.ndarray, width_voxels: float) -> None:
    fine = coarse_to_fine_logits(thin_legs(width=width_voxels * H128), 128)
    assert ndimage.label(fine.volume > 0)[1] == 6
    assert iou(fine.volume > 0, dense_legs_inside) >= 0.995


def test_without_band_thin_legs_are_lost() -> None:
    """Plain MISE (straddling cells only) misses legs thinner than a coarse cell: the
    case the band exists for."""
    field = thin_legs(width=H128)
    fine = coarse_to_fine_logits(field, 128, band=0.0, dilation=0, slope_band=0.0)
    assert ndimage.label(fine.volume > 0)[1] < 6


@settings(max_examples=8)
@given(
    center=st.tuples(*(st.floats(-0.15, 0.15),) * 3),
    radius=st.floats(0.05, 0.3),
)
def test_random_spheres_match_dense_at_32(center, radius) -> None:
    field = union_of([Sphere(center=center, radius=radius)], width=1.1 / 32)
    dense = dense_logits(field, 32)
    fine = coarse_to_fine_logits(field, 32, coarse_resolution=8)
    np.testing.assert_array_equal(fine.volume > 0, dense.volume > 0)


@pytest.mark.parametrize(
    "resolution, start", [(64, 16), (128, 16), (32, 16), (48, 24), (96, 24), (80, 20), (37, 37), (24, 24), (8, 8)]
)
def test_coarse_start_nests_and_never_starts_coarser_than_the_default(resolution: int, start: int) -> None:
    assert coarse_start(resolution) == start
    assert start >= min(resolution, DEFAULT_COARSE_RESOLUTION)


def test_a_resolution_off_the_powers_of_two_meshes_like_dense() -> None:
    field = sphere(H128)
    fine = coarse_to_fine_logits(field, 48)
    np.testing.assert_array_equal(fine.volume > 0, dense_logits(field, 48).volume > 0)
    assert fine.queries < 49**3


@pytest.mark.parametrize("resolution, coarse", [(96, 32), (128, 48), (16, 32)])
def test_resolutions_must_nest(resolution: int, coarse: int) -> None:
    with pytest.raises(ValueError, match="power of two"):
        coarse_to_fine_logits(sphere(H128), resolution, coarse_resolution=coarse)


def test_cell_slope_of_a_linear_field_is_its_gradient() -> None:
    i, j, k = np.meshgrid(*(np.arange(6.0),) * 3, indexing="ij")
    slope = cell_slope((3.0 * i - 4.0 * k).astype(np.float32))
    assert slope.shape == (5, 5, 5)
    np.testing.assert_allclose(slope, 5.0, rtol=1e-6)


def test_cell_slope_with_every_sample_measured_is_numpys_gradient() -> None:
    values = np.random.default_rng(0).normal(size=(6, 7, 5)).astype(np.float32)
    np.testing.assert_allclose(cell_slope(values, np.ones(values.shape, bool)), cell_slope(values), rtol=1e-6)


def test_the_step_to_skipped_space_is_not_a_slope() -> None:
    """A flat field next to skipped samples (set far below it) has no slope; without the
    mask the step to them reads as a steep one."""
    volume = np.full((6, 6, 6), -2.0, dtype=np.float32)
    measured = np.ones(volume.shape, dtype=bool)
    measured[:, :, :2] = False
    volume[~measured] = -20.0
    assert cell_slope(volume)[:, :, 1:3].min() > 5.0
    np.testing.assert_array_equal(cell_slope(volume, measured)[:, :, 2:], 0.0)
    assert cell_slope(volume, measured)[:, :, :1].max() == 0.0  # skipped on both sides


def test_skipped_samples_do_not_widen_the_band() -> None:
    """A sphere whose outside beyond a shell is skipped (as empty space is): the slope
    band ignores the step to the skipped samples, so fewer queries, the same surface."""
    field = sphere(width=4 * H128)
    dense = dense_logits(field, 64)
    skipped = dense.volume < -6.0
    plain = coarse_to_fine_logits(lambda p: _skip(field, p, skipped), 64)
    aware = coarse_to_fine_logits(lambda p: _skip(field, p, skipped), 64, skipped=skipped)
    np.testing.assert_array_equal(aware.volume > 0, dense.volume > 0)
    np.testing.assert_array_equal(aware.volume > 0, plain.volume > 0)
    assert aware.queries < plain.queries


def _skip(field, points: np.ndarray, skipped: np.ndarray):
    """``field`` with EMPTY_LOGIT (-20) at the samples of the 64³ decoding grid in ``skipped``."""
    logits, weights = field(points)
    index = np.rint((points + 0.55) / (1.1 / 64)).astype(int)
    out = np.where(skipped[tuple(index.T)], -20.0, logits).astype(np.float32)
    return out, weights


def test_a_fixed_band_at_a_16_cube_start_loses_thin_legs_the_slope_band_keeps() -> None:
    """Why the band follows the slope: a sharp field (1 logit per fine voxel) needs a
    fixed band of ~7 logits at a 16³ start; the slope band keeps all six legs anyway."""
    field = thin_legs(width=H128)
    fixed = coarse_to_fine_logits(field, 128, coarse_resolution=16, band=1.0, slope_band=0.0)
    assert ndimage.label(fixed.volume > 0)[1] < 6
    sloped = coarse_to_fine_logits(field, 128, coarse_resolution=16)
    assert ndimage.label(sloped.volume > 0)[1] == 6


def thin_plate(width: float):
    """A slab 0.024 thick with a leg of radius 0.012 under it: thinner than a 16³ cell."""
    return union_of(
        [
            Box(center=(0.0, 0.0, 0.0), half_extents=(0.35, 0.012, 0.3)),
            Cylinder(center=(0.1, -0.2, 0.1), radius=0.012, half_height=0.2),
        ],
        width=width,
    )


def test_surface_exits_finds_the_neighbour_behind_a_crossed_face() -> None:
    active = np.zeros((3, 3, 3), dtype=bool)
    active[1, 1, 1] = True
    inside = np.zeros((7, 7, 7), dtype=bool)
    inside[3, 3, 3] = True  # the refined cell's centre: no face crossed
    assert not surface_exits(inside, active).any()
    inside[4, 3, 3] = True  # the centre of its +x face
    grow = surface_exits(inside, active)
    assert grow.sum() == 1 and grow[2, 1, 1]
    active[2, 1, 1] = True  # the neighbour already refined: nothing to add
    assert not surface_exits(inside, active).any()


@pytest.mark.parametrize("make_field", [boxes, thin_plate], ids=["boxes", "thin-plate"])
def test_following_the_surface_closes_what_plain_mise_leaves_open(make_field) -> None:
    """With no band (plain MISE) the last level misses the surface where it leaves the
    straddling cells; following it through the faces it crosses recovers all of it."""
    field = make_field(width=H128)
    dense = dense_logits(field, 128).volume > 0
    plain = {"band": 0.0, "dilation": 0, "slope_band": 0.0}
    unfollowed = coarse_to_fine_logits(field, 128, follow_surface=False, **plain)
    followed = coarse_to_fine_logits(field, 128, follow_surface=True, **plain)
    assert np.count_nonzero((unfollowed.volume > 0) != dense) > 0
    np.testing.assert_array_equal(followed.volume > 0, dense)
    assert followed.queries == np.count_nonzero(followed.evaluated)


def test_following_at_the_last_level_asks_fewer_queries_than_the_slope_band_and_matches_it() -> None:
    field = thin_legs(width=H128)
    whole = {"fine_band": None}  # the comparison is between rules for whole coarse cells
    sloped = coarse_to_fine_logits(field, 128, final_slope_band=None, follow_surface=False, **whole)
    followed = coarse_to_fine_logits(field, 128, **whole)
    np.testing.assert_array_equal(followed.volume > 0, sloped.volume > 0)
    assert followed.queries < sloped.queries


def test_cell_boxes_grow_the_cells_box_by_one_cell_on_both_grids() -> None:
    from splice_neural.meshing.coarse_to_fine import cell_boxes

    cells = np.zeros((8, 8, 8), dtype=bool)
    cells[0, 3, 5] = cells[2, 4, 7] = True
    coarse, fine = cell_boxes(cells)
    assert [(s.start, s.stop) for s in coarse] == [(0, 4), (2, 6), (4, 8)]
    assert [(s.start, s.stop) for s in fine] == [(0, 9), (4, 13), (8, 17)]
    assert cells[coarse].sum() == cells.sum()
