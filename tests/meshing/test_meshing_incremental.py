"""Incremental re-meshing after an edit, and colouring faces from grid labels."""

from __future__ import annotations

import attrs
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_core.errors import InvalidValueError
from splice_core.samples import geometric_chair
from splice_core.shape import PartShape
from splice_neural.decoding import decode_mesh
from splice_neural.meshing.analytic import Sphere, union_of
from splice_neural.meshing.corner_grid import GridSpec
from splice_neural.meshing.ellipsoid import ellipsoids_mask
from splice_neural.meshing.grid_field import GridField
from splice_neural.meshing.incremental import edit_stale_region, ellipsoid_mask, replaced_parts
from splice_neural.meshing.mesh import mesh_field
from tests.strategies import gaussians

H64 = 1.1 / 64


def local_field(shape: PartShape, sharpness: float = 8.0, floor: float = -8.0):
    """An exactly local field of a part set: per part ``clip(k (1 - d), floor, k)`` with
    ``d`` the Mahalanobis distance at 1.75 sigma; union = max, weights = one-hot argmax.
    Beyond ``d = 2`` a part contributes exactly ``floor``, so samples outside its grown
    ellipsoid (3 sigma + margin) cannot see it."""
    parts = [p for p in shape.parts if p.valid]
    index = np.array([i for i, p in enumerate(shape.parts) if p.valid])

    def field(points: np.ndarray):
        per_part = []
        for part in parts:
            local = (points.astype(np.float64) - part.g.center) @ part.g.rotation / (1.75 * part.g.radii)
            d = np.sqrt(np.einsum("nk,nk->n", local, local))
            per_part.append(np.clip(sharpness * (1.0 - d), floor, sharpness))
        stacked = np.stack(per_part, axis=1)
        weights = np.zeros((len(points), len(shape)), np.float32)
        weights[np.arange(len(points)), index[np.argmax(stacked, axis=1)]] = 1.0
        return stacked.max(axis=1).astype(np.float32), weights

    return field


def moved(shape: PartShape, index: int, offset) -> PartShape:
    part = shape.parts[index]
    return shape.replace_parts({index: part.with_pose(part.g.translated(offset))})


def test_replaced_parts_uses_identity() -> None:
    chair = geometric_chair(dim_z=8)
    after = moved(chair, 2, (0.1, 0, 0))
    removed, added = replaced_parts(chair, after)
    assert removed == [chair.parts[2]] and added == [after.parts[2]]
    assert replaced_parts(chair, chair) == ([], [])


def _brute_force_inside(spec: GridSpec, gaussian, scale: float, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Every sample's squared local radius, and the mask it gives (the definition)."""
    points = spec.points(np.arange(spec.size))
    local = (points - gaussian.center) @ gaussian.rotation / (scale * gaussian.radii + margin)
    q = np.einsum("nk,nk->n", local, local).reshape(spec.shape)
    return q, q <= 1.0


def test_ellipsoid_mask_matches_brute_force() -> None:
    spec = GridSpec(bounds=(-0.55, 0.55), resolution=32)
    part = geometric_chair(dim_z=8).parts[1]
    mask = ellipsoid_mask(spec, part.g, scale=2.0, margin=0.03)
    _, expected = _brute_force_inside(spec, part.g, 2.0, 0.03)
    np.testing.assert_array_equal(mask, expected)
    assert 0 < mask.sum() < mask.size


@settings(max_examples=60, deadline=None)
@given(
    st.lists(gaussians(), min_size=1, max_size=3),
    st.sampled_from([8, 17, 32]),
    st.floats(0.5, 5.0),
    st.floats(0.0, 0.05),
)
def test_ellipsoid_masks_match_the_definition_for_rotated_parts(group, resolution, scale, margin) -> None:
    # The masks expand the quadratic form over the grid's axes; it must be the same set
    # (ellipsoids cut by the grid's edge included), up to rounding on the boundary itself.
    spec = GridSpec(bounds=(-0.4, 0.45), resolution=resolution)
    union = ellipsoids_mask(spec, group, scale=scale, margin=margin)
    expected_union = np.zeros(spec.shape, dtype=bool)
    for gaussian in group:
        q, expected = _brute_force_inside(spec, gaussian, scale, margin)
        mask = ellipsoid_mask(spec, gaussian, scale=scale, margin=margin)
        on_boundary = np.abs(q - 1.0) < 1e-9
        np.testing.assert_array_equal(mask[~on_boundary], expected[~on_boundary])
        expected_union |= mask
    np.testing.assert_array_equal(union, expected_union)


@pytest.mark.parametrize("method", ["coarse_to_fine", "dense"])
def test_update_after_move_equals_full_decode_on_a_local_field(method: str) -> None:
    chair = geometric_chair(dim_z=8)
    before = mesh_field(local_field(chair), 64, method=method, color_at="grid")
    after_shape = moved(chair, 3, (0.08, 0.0, -0.05))
    full = mesh_field(local_field(after_shape), 64, method=method, color_at="grid")
    stale = edit_stale_region(before.grid.spec, chair, after_shape)
    update = mesh_field(local_field(after_shape), 64, method=method, color_at="grid", previous=before.grid, stale=stale)
    np.testing.assert_array_equal(update.grid.volume, full.grid.volume)
    np.testing.assert_array_equal(update.grid.evaluated, full.grid.evaluated)
    np.testing.assert_array_equal(update.grid.labels, full.grid.labels)
    np.testing.assert_array_equal(update.face_part, full.face_part)
    assert update.grid_queries < full.grid_queries / 3


def test_update_of_an_unchanged_shape_queries_nothing() -> None:
    chair = geometric_chair(dim_z=8)
    before = mesh_field(local_field(chair), 64, color_at="grid")
    stale = edit_stale_region(before.grid.spec, chair, chair)
    again = mesh_field(local_field(chair), 64, color_at="grid", previous=before.grid, stale=stale)
    assert again.grid_queries == 0 and again.color_queries == 0
    np.testing.assert_array_equal(again.mesh.vertices, before.mesh.vertices)


def test_grid_colouring_agrees_with_face_queries() -> None:
    field = union_of([Sphere(center=(-0.2, 0, 0), radius=0.2), Sphere(center=(0.2, 0.02, 0), radius=0.22)], width=H64)
    by_faces = mesh_field(field, 64, color_at="faces")
    by_grid = mesh_field(field, 64, color_at="grid")
    np.testing.assert_array_equal(by_grid.mesh.faces, by_faces.mesh.faces)
    assert by_grid.color_queries == 0
    assert np.mean(by_grid.face_part == by_faces.face_part) > 0.97
    assert set(np.unique(by_grid.face_part)) == {0, 1}


def test_previous_grid_must_match() -> None:
    chair = geometric_chair(dim_z=8)
    before = mesh_field(local_field(chair), 32, color_at="grid")
    spec64 = GridSpec(bounds=(-0.55, 0.55), resolution=64)
    with pytest.raises(InvalidValueError, match="different grid"):
        GridField(local_field(chair), spec64, previous=before.grid, stale=np.zeros(spec64.shape, bool))
    with pytest.raises(InvalidValueError, match="stale"):
        GridField(local_field(chair), before.grid.spec, previous=before.grid, stale=None)
    faces_only = mesh_field(local_field(chair), 32, color_at="faces")
    with pytest.raises(InvalidValueError, match="no part labels"):
        GridField(
            local_field(chair),
            faces_only.grid.spec,
            record_labels=True,
            previous=faces_only.grid,
            stale=np.zeros(faces_only.grid.spec.shape, bool),
        )


def test_decode_mesh_reuses_the_previous_grid_with_a_real_backend() -> None:
    from splice_backends.eager import EagerBackend
    from tests.tiny_models import tiny_model

    backend = EagerBackend(tiny_model(seed=3))
    chair = geometric_chair(dim_z=8)
    first = decode_mesh(chair, backend, resolution=32, method="dense")
    assert first.grid.weights is not None and len(first.grid.weights.index) == first.grid_queries
    same = decode_mesh(chair, backend, resolution=32, method="dense", previous=first, previous_shape=chair)
    assert same.grid_queries == 0
    np.testing.assert_array_equal(same.grid.volume, first.grid.volume)
    after = moved(chair, 0, (0.05, 0, 0))
    update = decode_mesh(after, backend, resolution=32, method="dense", previous=first, previous_shape=chair)
    full = decode_mesh(after, backend, resolution=32, method="dense")
    assert 0 < update.grid_queries < full.grid_queries
    np.testing.assert_allclose(update.grid.volume, full.grid.volume, atol=1e-3)
    # Its weights serve the next edit: every evaluated, non-skipped sample has a row.
    assert len(update.grid.weights.index) == full.grid_queries


def test_without_the_previous_weights_the_shape_is_decoded_in_full() -> None:
    from splice_backends.eager import EagerBackend
    from tests.tiny_models import tiny_model

    backend = EagerBackend(tiny_model(seed=3))
    chair = geometric_chair(dim_z=8)
    first = decode_mesh(chair, backend, resolution=32)
    bare = attrs.evolve(first, grid=attrs.evolve(first.grid, weights=None))
    after = moved(chair, 0, (0.05, 0, 0))
    again = decode_mesh(after, backend, resolution=32, previous=bare, previous_shape=chair)
    assert again.grid_queries == decode_mesh(after, backend, resolution=32).grid_queries
