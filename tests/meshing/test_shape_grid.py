"""The grid follows the shape: grown around parts that left the decoding box, unchanged otherwise."""

import numpy as np
import pytest

from splice_backends.eager import EagerBackend
from splice_backends.proxy import BOX_HALF_EXTENT_SIGMAS, GaussianBoxBackend
from splice_core import Editor, Part, PartShape, PluginRegistry
from splice_core.backend import DECODING_BOX, EMPTY_LOGIT
from splice_core.samples import box_gaussian, sample_shape
from splice_neural.decoding import decode_mesh
from splice_neural.meshing import mesh_field
from splice_neural.meshing.coarse_to_fine import DEFAULT_COARSE_RESOLUTION
from splice_neural.meshing.corner_grid import MAX_RESOLUTION, GridSpec, dense_logits
from splice_neural.meshing.empty_space import empty_space
from splice_neural.meshing.shape_grid import MAX_EXTENT, escaping_parts, plan_grid, unreachable
from tests.strategies import DIM_Z
from tests.tiny_models import tiny_model

OLD_BOX = np.array([[DECODING_BOX[0]] * 3, [DECODING_BOX[1]] * 3])


def table(dim_z: int = DIM_Z) -> PartShape:
    """A box table filling [-0.5, 0.5] in x: top, two legs."""
    rng = np.random.default_rng(0)
    boxes = [
        ("top", (0.0, 0.2, 0.0), (1.0, 0.06, 0.7)),
        ("leg", (-0.45, -0.15, -0.3), (0.05, 0.64, 0.05)),
        ("leg", (0.45, -0.15, 0.3), (0.05, 0.64, 0.05)),
    ]
    parts = [Part(z=rng.standard_normal(dim_z), g=box_gaussian(c, s), label=label) for label, c, s in boxes]
    return PartShape(parts=parts, metadata={"name": "box-table"})


def scaled_top(factor: float = 1.25) -> PartShape:
    editor = Editor(table(), registry=PluginRegistry(autoload=False))
    editor.apply("scale", parts="top", factors=factor)
    return editor.shape


@pytest.fixture(scope="module")
def network():
    return EagerBackend(tiny_model(seed=1, latent_dim=DIM_Z, attention_local_features=True), device="cpu")


def test_a_table_top_scaled_by_a_quarter_is_no_longer_cut_at_the_box():
    shape, proxy = scaled_top(), GaussianBoxBackend()
    top = shape.parts[0]
    expected_half_x = BOX_HALF_EXTENT_SIGMAS * top.g.radii[0]  # the proxy draws the top's box
    assert expected_half_x > DECODING_BOX[1] + 0.05
    clipped = decode_mesh(shape, proxy, resolution=64).mesh  # the default: the fixed decoding box
    assert clipped.bounds[1, 0] < DECODING_BOX[1] + 1e-3  # capped flat at the old, fixed box
    mesh = decode_mesh(shape, proxy, resolution=64, follow_shape=True).mesh
    voxel = (DECODING_BOX[1] - DECODING_BOX[0]) / 64
    np.testing.assert_allclose(mesh.bounds[:, 0], [-expected_half_x, expected_half_x], atol=voxel)
    np.testing.assert_allclose(mesh.bounds[1, 2], BOX_HALF_EXTENT_SIGMAS * top.g.radii[2], atol=voxel)
    # Only the top grew: the legs and the rest of the table are where they were (up to
    # float32 rounding of marching-cubes vertices measured from another grid origin).
    np.testing.assert_allclose(mesh.bounds[:, 1], clipped.bounds[:, 1], atol=1e-6)


@pytest.mark.parametrize("method", ["coarse_to_fine", "dense"])
def test_the_grown_grid_keeps_the_voxel_size_and_the_old_samples(method):
    plan = plan_grid(scaled_top(), 64, method=method)
    assert plan.grown and [p.label for p in plan.escaping] == ["top"]
    np.testing.assert_allclose(plan.spec.spacing, (DECODING_BOX[1] - DECODING_BOX[0]) / 64)
    offset = (OLD_BOX[0] - plan.bounds[0]) / plan.spec.spacing
    np.testing.assert_allclose(offset, np.rint(offset), atol=1e-6)  # the old box's samples are grid samples
    assert np.all(plan.bounds[0] <= OLD_BOX[0]) and np.all(plan.bounds[1] >= OLD_BOX[1])
    if method == "coarse_to_fine":
        # still DEFAULT_COARSE_RESOLUTION·2^k levels of the same coarse cell
        assert plan.resolution == (64 // DEFAULT_COARSE_RESOLUTION) * plan.coarse_resolution


def test_inside_the_old_box_the_grown_grid_samples_the_same_field(network):
    shape = scaled_top()
    plan = plan_grid(shape, 32, method="dense")
    field = network.field(shape, with_attention=False)
    grown = dense_logits(field, plan.resolution, bounds=plan.bounds).volume
    old = dense_logits(field, 32).volume
    start = np.rint((OLD_BOX[0] - plan.bounds[0]) / plan.spec.spacing).astype(int)
    inner = grown[start[0] : start[0] + 33, start[1] : start[1] + 33, start[2] : start[2] + 33]
    np.testing.assert_allclose(inner, old, atol=1e-5)


def test_beyond_the_box_only_the_escaping_parts_reach_is_queried(network):
    shape = scaled_top()
    plan = plan_grid(shape, 64)
    skip = unreachable(plan.spec, plan.escaping)
    assert skip.any() and not skip.all()
    result = decode_mesh(shape, network, resolution=64, follow_shape=True)
    assert result.grid.spec.resolution == plan.resolution
    # What the sampler asked for there was answered without the decoder; what it
    # interpolated (cells of the last level the surface does not cross) stays outside.
    asked = skip & result.grid.evaluated
    assert asked.any()
    np.testing.assert_array_equal(result.grid.volume[asked], EMPTY_LOGIT)
    assert np.all(result.grid.volume[skip] < 0)
    # Far below the table, outside the box, nothing is asked: no floaters from an
    # untrained region.
    points = result.grid.spec.points(np.flatnonzero(~skip))
    outside = np.any(np.abs(points) > DECODING_BOX[1] + 1e-9, axis=1)
    assert np.all(np.abs(points[outside, 1] - 0.2) < 0.2)  # the top's height band


@pytest.mark.parametrize("backend", ["proxy", "network"])
def test_an_unedited_sample_shape_meshes_exactly_as_before(backend, network):
    shape = sample_shape("chair")
    assert escaping_parts(shape) == () and not plan_grid(shape, 64).grown
    if backend == "proxy":
        decoder = GaussianBoxBackend()
    else:
        decoder = EagerBackend(tiny_model(seed=1, latent_dim=shape.dim_z, attention_local_features=True), device="cpu")
    now = decode_mesh(shape, decoder, resolution=64, follow_shape=True)
    spec = GridSpec(bounds=DECODING_BOX, resolution=64)
    before = mesh_field(
        decoder.field(shape), resolution=64, bounds=DECODING_BOX, color_at="grid", skip=empty_space(spec, shape)
    )
    np.testing.assert_array_equal(now.mesh.vertices, before.mesh.vertices)
    np.testing.assert_array_equal(now.mesh.faces, before.mesh.faces)
    np.testing.assert_array_equal(now.face_part, before.face_part)
    assert now.grid_queries == before.grid_queries


def test_the_grid_is_capped():
    editor = Editor(table(), registry=PluginRegistry(autoload=False))
    editor.apply("move", parts="top", offset=(5.0, 0.0, 0.0))
    plan = plan_grid(editor.shape, 128)
    assert np.all(np.abs(plan.bounds) <= MAX_EXTENT + 1e-9)
    assert plan.resolution <= MAX_RESOLUTION
    assert plan_grid(scaled_top(), MAX_RESOLUTION, coarse_resolution=64).resolution == MAX_RESOLUTION


def test_an_edit_that_grows_the_grid_remeshes_in_full_then_updates_on_it(network):
    shape = table()
    before = decode_mesh(shape, network, resolution=64, follow_shape=True)
    editor = Editor(shape, registry=PluginRegistry(autoload=False))
    editor.apply("scale", parts="top", factors=1.25)
    grown = editor.shape
    update = decode_mesh(grown, network, resolution=64, previous=before, previous_shape=shape, follow_shape=True)
    full = decode_mesh(grown, network, resolution=64, follow_shape=True)
    np.testing.assert_array_equal(update.grid.volume, full.grid.volume)
    assert update.grid_queries == full.grid_queries  # a new grid: nothing to reuse
    editor.apply("move", parts=1, offset=(0.0, 0.02, 0.0))  # a leg: the grid stays as it is
    again = decode_mesh(editor.shape, network, resolution=64, previous=update, previous_shape=grown, follow_shape=True)
    assert np.array_equal(again.grid.spec.bounds, update.grid.spec.bounds)
    assert again.grid_queries < full.grid_queries / 2  # only the leg's region was decoded again


def test_the_fixed_box_stays_the_default_and_excludes_following():
    shape = scaled_top()
    result = decode_mesh(shape, GaussianBoxBackend(), resolution=32)
    assert result.grid.spec.resolution == 32  # grids of any two shapes line up (grid IoU)
    with pytest.raises(ValueError, match="not both"):
        decode_mesh(shape, GaussianBoxBackend(), resolution=32, follow_shape=True, bounds=DECODING_BOX)
