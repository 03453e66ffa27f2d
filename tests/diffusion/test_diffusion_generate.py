import numpy as np
import pytest

from splice_core.errors import InvalidValueError
from splice_core.geometry import is_rotation_matrix
from splice_core.shape import PartShape
from splice_neural.diffusion import complete_shapes, generate_shapes, generate_with_structure
from tests.diffusion.diffusion_helpers import random_tiny_model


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
