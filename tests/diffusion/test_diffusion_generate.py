import numpy as np
import pytest

from splice_core.errors import InvalidValueError
from splice_core.geometry import is_rotation_matrix
from splice_core.shape import PartShape
from splice_neural.diffusion import complete_shapes, generate_shapes, generate_with_structure
from tests.diffusion.diffusion_helpers import LATENT, random_tiny_model


def _assert_valid(shape, max_parts):
    assert isinstance(shape, PartShape)
    assert 1 <= shape.n_valid <= max_parts
    for part in shape.parts:
        assert is_rotation_matrix(part.g.rotation)
        assert np.all(part.g.radii > 0) and np.all(np.isfinite(part.z))


def test_random_generation_gives_valid_shapes(model):
    shapes = generate_shapes(model, n=3, seed=0, steps=8)
    assert len(shapes) == 3
    for shape in shapes:
        _assert_valid(shape, model.config.max_parts)
    assert generate_shapes(model, n=3, seed=0, steps=8) == shapes
    assert generate_shapes(model, n=3, seed=1, steps=8) != shapes


def test_completion_holds_the_given_parts(model, chairs):
    shape = chairs[0]
    keep = [0, 1]
    results = complete_shapes(model, shape, keep=keep, n=2, seed=3, steps=8, resample=2)
    for result in results:
        _assert_valid(result, model.config.max_parts)
        assert result.parts[0] is shape.parts[0] and result.parts[1] is shape.parts[1]
        assert result.metadata["generator"] == "completion"
    with pytest.raises(InvalidValueError):
        complete_shapes(model, shape, keep=[99])


def test_structure_generation_keeps_poses_and_labels(model, chairs):
    shape = chairs[4]
    (result,) = generate_with_structure(model, shape, seed=2, steps=8)
    assert result.labels == shape.labels
    for before, after in zip(shape.parts, result.parts, strict=True):
        assert after.g == before.g
        assert not np.array_equal(after.z, before.z)
    _assert_valid(result, model.config.max_parts)


def test_guidance_is_deterministic_changes_samples_and_is_checked():
    model = random_tiny_model(categories=("chair", "table"))
    plain = generate_shapes(model, n=2, seed=3, steps=4, category="chair", guidance=1.0)
    guided = generate_shapes(model, n=2, seed=3, steps=4, category="chair", guidance=2.0)
    assert guided == generate_shapes(model, n=2, seed=3, steps=4, category="chair", guidance=2.0)
    assert guided != plain
    # without a category there is nothing to guide towards
    unguided = generate_shapes(model, n=2, seed=3, steps=4, guidance=1.0)
    assert generate_shapes(model, n=2, seed=3, steps=4, guidance=2.0) == unguided
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidValueError, match="guidance"):
            generate_shapes(model, n=1, seed=0, steps=2, category="chair", guidance=bad)


def test_a_check_draws_refused_shapes_again_deterministically(model):
    first = generate_shapes(model, n=4, seed=5, steps=4)
    calls = []

    def check(shape):  # refuses each first draw whose part count is odd, passes every later draw
        calls.append(shape)
        return shape.metadata["index"] in {s.metadata["index"] for s in calls[:-1]} or shape.n_valid % 2 == 0

    checked = generate_shapes(model, n=4, seed=5, steps=4, check=check, tries=3)
    assert {s.n_valid % 2 for s in first} == {0, 1}  # both branches below are exercised
    for before, after in zip(first, checked, strict=True):
        assert after.metadata["check"] == "passed"
        if before.n_valid % 2 == 0:  # passed at once: the first draw, unchanged
            assert after.metadata["draws"] == "1" and after.parts == before.parts
        else:
            assert after.metadata["draws"] == "2" and after.parts != before.parts
    calls.clear()
    assert generate_shapes(model, n=4, seed=5, steps=4, check=check, tries=3) == checked


def test_a_shape_refused_every_time_keeps_its_first_draw(model):
    first = generate_shapes(model, n=2, seed=1, steps=4)
    refused = generate_shapes(model, n=2, seed=1, steps=4, check=lambda shape: False, tries=3)
    assert [s.parts for s in refused] == [s.parts for s in first]
    assert all(s.metadata["draws"] == "3" and s.metadata["check"] == "failed" for s in refused)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(InvalidValueError, match="tries"):
            generate_shapes(model, n=1, steps=2, check=lambda shape: True, tries=bad)
    with pytest.raises(InvalidValueError, match="needs a check"):
        generate_shapes(model, n=1, steps=2, tries=2)


def test_the_well_formed_check_wants_enough_parts_in_one_piece():
    from splice_backends.proxy import GaussianBoxBackend
    from splice_core.gaussian import Gaussian
    from splice_core.part import Part
    from splice_neural.diffusion import WellFormedCheck

    def box(x, y):
        return Part(
            z=np.zeros(LATENT, np.float32), g=Gaussian(center=(x, y, 0.0), radii=(0.06, 0.06, 0.06), rotation=np.eye(3))
        )

    check = WellFormedCheck(GaussianBoxBackend(), resolution=24)
    touching = PartShape(parts=[box(0.15 * i - 0.2, 0.0) for i in range(4)])
    apart = PartShape(parts=[box(-0.3, -0.3), box(-0.3, 0.3), box(0.3, -0.3), box(0.3, 0.3)])
    assert check(touching)
    assert not check(apart)
    assert not check(PartShape(parts=touching.parts[:3]))  # three parts are too few
