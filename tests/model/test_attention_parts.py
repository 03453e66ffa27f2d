"""Decoding with each point attending to its K nearest parts only (``attention_parts``)."""

import attrs
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_backends.eager import EagerBackend
from splice_backends.torchscript import TorchScriptBackend
from splice_core import InvalidValueError
from splice_core.backend import PARITY_ATOL
from splice_core.gaussian import Gaussian
from splice_core.shape import PartShape
from splice_neural.model.decoder import DEFAULT_ATTENTION_PARTS, RESTRICT_FACTOR
from tests.strategies import DIM_Z, box_part, shapes, small_chair
from tests.tiny_models import tiny_model


@pytest.fixture(scope="module")
def model():
    network = tiny_model(seed=2, latent_dim=DIM_Z, attention_local_features=True)
    with torch.no_grad():  # logits of several units, so that what the parts contribute shows
        network.decoder.occupancy_mlp[-1].weight.mul_(30.0)
    return network


def _points(n=400, seed=0):
    return np.random.default_rng(seed).uniform(-0.6, 0.6, (n, 3)).astype(np.float32)


def _decode(model, shape, parts, points):
    backend = EagerBackend(model, device="cpu", attention_parts=parts)
    return backend.occupancy(backend.embed(shape), points, with_attention=True)


def _with_far_parts(shape: PartShape, count: int) -> PartShape:
    """``shape`` plus ``count`` copies of its first part moved far outside the box."""
    poses = [Gaussian(center=(4.0 + k, 4.0, 4.0), radii=(0.05, 0.05, 0.05), rotation=np.eye(3)) for k in range(count)]
    far = [attrs.evolve(shape.parts[0], g=g) for g in poses]
    return PartShape(parts=[*shape.parts, *far])


def test_the_nearest_parts_decode_as_all_when_the_others_are_far(model):
    shape = _with_far_parts(small_chair(), 6)  # 10 parts, 6 of them hundreds of σ away
    points = _points()
    full_logits, full_attention = _decode(model, shape, 0, points)
    near_logits, near_attention = _decode(model, shape, 4, points)
    assert np.abs(near_logits - full_logits).max() <= 1e-5
    assert np.abs(near_attention - full_attention).max() <= 1e-5
    assert np.all(near_attention[:, 4:] == 0.0)  # the far parts get no weight at all


def _overlapping(count: int = 6) -> PartShape:
    """``count`` wide parts about the origin: every point is within a few σ of each."""
    centres = np.random.default_rng(1).uniform(-0.1, 0.1, (count, 3))
    parts = [box_part(tuple(c), (1.2, 1.0, 1.1), "blob", k) for k, c in enumerate(centres)]
    return PartShape(parts=parts)


def test_a_restriction_that_bites_changes_the_field_and_keeps_weights_normalised(model):
    shape = _overlapping()
    points = _points()
    full_logits, full_attention = _decode(model, shape, 0, points)
    near_logits, attention = _decode(model, shape, 2, points)
    assert np.all((full_attention > 1e-3).sum(1) == len(shape))  # the tiny net's far parts carry weight
    assert np.abs(near_logits - full_logits).max() > 1e-3
    assert attention.shape == (len(points), len(shape))
    np.testing.assert_allclose(attention.sum(1), 1.0, atol=1e-5)
    assert np.all((attention > 0).sum(1) <= 2)  # every head's weight is on the same two parts
    # Fewer than RESTRICT_FACTOR × K parts are not restricted: the decoder is the full one.
    same_logits, _ = _decode(model, shape, len(shape) // RESTRICT_FACTOR + 1, points)
    np.testing.assert_array_equal(same_logits, full_logits)


@settings(max_examples=12, deadline=None)
@given(shapes(min_parts=1, max_parts=12), st.integers(1, 5), st.integers(0, 1000))
def test_torchscript_restricts_attention_like_eager(model, shape, parts, seed):
    eager = EagerBackend(model, device="cpu", attention_parts=parts)
    scripted = _scripted(model, parts)
    pts = _points(300, seed)
    a_logits, a_att = eager.occupancy(eager.embed(shape), pts, with_attention=True)
    b_logits, b_att = scripted.occupancy(scripted.embed(shape), pts, with_attention=True)
    assert np.abs(a_logits - b_logits).max() <= PARITY_ATOL
    assert np.abs(a_att - b_att).max() <= PARITY_ATOL


_SCRIPTED: dict[int, TorchScriptBackend] = {}


def _scripted(model, parts):
    # Scripting takes a second; one backend per K serves every example.
    if parts not in _SCRIPTED:
        _SCRIPTED[parts] = TorchScriptBackend(model, device="cpu", attention_parts=parts)
    return _SCRIPTED[parts]


def test_the_default_and_bad_values(model):
    assert EagerBackend(model, device="cpu").attention_parts == DEFAULT_ATTENTION_PARTS
    plain = tiny_model(latent_dim=DIM_Z, attention_gaussian_bias=False)
    assert EagerBackend(plain, device="cpu").attention_parts == 0  # no distance to rank parts by
    for bad in (-1, "some", 2.5, True):
        with pytest.raises(InvalidValueError, match="attention_parts"):
            EagerBackend(model, device="cpu", attention_parts=bad)
    with pytest.raises(InvalidValueError, match="distance bias"):
        EagerBackend(plain, device="cpu", attention_parts=4)


def test_training_batches_with_masked_parts_still_decode_with_a_restriction(model):
    torch.manual_seed(0)
    h = model.embed(torch.randn(2, 5, DIM_Z), _packed_poses(2, 5), torch.ones(2, 5, dtype=torch.bool))
    valid = torch.tensor([[True, True, True, False, False], [True] * 5])
    points = torch.rand(2, 64, 3) - 0.5
    with torch.no_grad():
        logits, attention = model.decode(h, valid, points, 2)
    assert torch.isfinite(logits).all()
    assert torch.all(attention[0, :, 3:] == 0.0)  # masked parts are ranked last: never selected
    assert torch.all((attention[1] > 0).sum(-1) <= 2)
    torch.testing.assert_close(attention.sum(-1), torch.ones(2, 64))


def _packed_poses(batch, parts):
    g = torch.zeros(batch, parts, 15)
    g[..., :3] = torch.rand(batch, parts, 3) - 0.5
    g[..., 3:6] = 0.1
    g[..., 6:15] = torch.eye(3).reshape(9)
    return g
