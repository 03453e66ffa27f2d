"""The windowed decoder (``attention_window``): a part changes the field nowhere beyond R σ."""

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
from splice_neural.model.attention import MultiHeadAttention
from tests.strategies import DIM_Z, box_part, small_chair
from tests.tiny_models import tiny_model, tiny_model_config

WINDOW = 2.5


@pytest.fixture(scope="module")
def model():
    network = tiny_model(seed=4, latent_dim=DIM_Z, attention_local_features=True, attention_window=WINDOW)
    with torch.no_grad():  # logits of several units, so that what the parts contribute shows
        network.decoder.occupancy_mlp[-1].weight.mul_(30.0)
        for block in network.decoder.blocks:  # a "nothing here" value unlike the parts'
            block.attention.null_value.normal_(0.0, 1.0)
    return network


def _points(n=3000, seed=0):
    return np.random.default_rng(seed).uniform(-0.6, 0.6, (n, 3)).astype(np.float32)


def _decode(model, shape, points):
    backend = EagerBackend(model, device="cpu")
    return backend.occupancy(backend.embed(shape), points, with_attention=True)


def _outside(gaussian: Gaussian, points: np.ndarray, sigmas: float) -> np.ndarray:
    local = (points - gaussian.center) @ gaussian.rotation / gaussian.radii
    return (local**2).sum(-1) >= sigmas**2


def test_the_window_needs_the_distance_bias_and_is_off_by_default():
    assert tiny_model_config().attention_window == 0.0
    with pytest.raises(InvalidValueError, match="attention_window needs attention_gaussian_bias"):
        tiny_model_config(attention_window=3.0, attention_gaussian_bias=False)
    # Off, the decoder holds no "nothing here" weights: checkpoints saved before load as they were.
    assert not any("null_" in name for name in tiny_model().state_dict())
    assert any("null_" in name for name in tiny_model(attention_window=3.0).state_dict())


@settings(max_examples=12, deadline=None)
@given(
    st.tuples(*(st.floats(-0.25, 0.25) for _ in range(3))),
    st.floats(0.6, 1.6),
    st.floats(-1.5, 1.5),
)
def test_an_edit_changes_nothing_beyond_the_window_of_the_edited_part(model, offset, scale, angle):
    """Move, scale and turn the back: every point beyond R σ of it, before and after,
    decodes to the same logit (the weights there are exactly 0)."""
    before = small_chair()
    back = before.parts[1].g
    turn = np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]])
    moved = Gaussian(center=back.center + np.asarray(offset), radii=back.radii * scale, rotation=turn @ back.rotation)
    after = PartShape(parts=[before.parts[0], attrs.evolve(before.parts[1], g=moved), *before.parts[2:]])
    points = _points()
    old, old_attention = _decode(model, before, points)
    new, _ = _decode(model, after, points)
    away = _outside(back, points, WINDOW) & _outside(moved, points, WINDOW)
    assert away.sum() > 100
    assert np.abs(new[away] - old[away]).max() <= 1e-5
    assert np.all(old_attention[_outside(back, points, WINDOW), 1] <= 1e-30)
    assert np.abs(new[~away] - old[~away]).max() > 1e-3  # near the back the edit shows


def test_far_from_every_part_the_field_does_not_depend_on_the_parts(model):
    """Beyond every part's window only the point's own encoding is left (φ(x) enters the
    queries and the final MLP), whatever the parts are."""
    shape = small_chair()
    other = PartShape(parts=[attrs.evolve(p, z=-p.z) for p in shape.parts[:3]])
    far = np.array([[5.0, 5.0, 5.0], [-6.0, 3.0, 4.0], [0.0, -9.0, 0.0]], np.float32)
    logits, attention = _decode(model, shape, far)
    again, _ = _decode(model, other, far)
    assert np.abs(logits - again).max() <= 1e-6
    assert np.all(attention <= 1e-30)  # all the weight on the "nothing here" key


def test_torchscript_decodes_the_window_as_eager(model):
    shape, points = small_chair(), _points(800, seed=1)
    eager = EagerBackend(model, device="cpu")
    scripted = TorchScriptBackend(model, device="cpu")
    a, _ = eager.occupancy(eager.embed(shape), points)
    b, _ = scripted.occupancy(scripted.embed(shape), points)
    assert np.abs(a - b).max() <= PARITY_ATOL


def test_a_windowed_decoder_trains_without_nan(model):
    from splice_neural.model.network import SpliceModel

    torch.manual_seed(0)
    net = SpliceModel(model.config).train()
    z = torch.randn(2, 3, DIM_Z)
    g = torch.zeros(2, 3, 15)
    g[..., 3:6] = 0.05
    g[..., 6:15] = torch.eye(3).reshape(9)
    points = torch.rand(2, 200, 3) - 0.5  # most of them beyond every part's window
    valid = torch.ones(2, 3, dtype=torch.bool)
    logits, _ = net.decode(net.embed(z, g, valid), valid, points)
    logits.square().mean().backward()
    grads = [p.grad for p in net.decoder.parameters() if p.grad is not None]
    assert grads and all(torch.isfinite(grad).all() for grad in grads)


def test_the_mesher_stops_asking_the_decoder_at_the_window(model):
    """Beyond R σ of every part the windowed field is the same for every shape, so
    decode_mesh skips it (``empty_sigmas``); a decoder without a window keeps 5 σ."""
    from splice_core.backend import EMPTY_LOGIT
    from splice_neural.decoding import decode_mesh, empty_sigmas
    from splice_neural.meshing.empty_space import EMPTY_MARGIN, EMPTY_SIGMAS, reachable

    backend = EagerBackend(model, device="cpu")
    assert empty_sigmas(backend) == WINDOW
    assert empty_sigmas(EagerBackend(tiny_model(seed=0, latent_dim=DIM_Z), device="cpu")) == EMPTY_SIGMAS
    wide = EagerBackend(tiny_model(seed=0, latent_dim=DIM_Z, attention_window=9.0), device="cpu")
    assert empty_sigmas(wide) == EMPTY_SIGMAS
    shape = small_chair()
    result = decode_mesh(shape, backend, resolution=32)
    spec = result.grid.spec
    within = reachable(spec, shape, sigmas=WINDOW, margin=EMPTY_MARGIN)
    between = ~within & reachable(spec, shape, sigmas=EMPTY_SIGMAS, margin=EMPTY_MARGIN)
    assert between.sum() > 100  # samples a 5 σ rule would have asked the decoder about
    assert np.all(result.grid.volume[~within] == EMPTY_LOGIT)  # not asked: set, not decoded
    assert result.grid_queries <= within.sum()


def _many_parts() -> PartShape:
    """The small chair and 6 rods on a ring around it: 10 parts, few of them in reach of
    any one point (and fewer than 16, so the softmax is the written-out one, which gives
    masked parts e⁻⁸⁰ rather than 0)."""
    chair = small_chair()
    angles = np.linspace(0.0, 2 * np.pi, 6, endpoint=False)
    rods = [
        box_part((0.45 * np.cos(a), 0.1 * np.sin(3 * a), 0.45 * np.sin(a)), (0.04, 0.3, 0.04), "rod", 10 + k)
        for k, a in enumerate(angles)
    ]
    return PartShape(parts=[*chair.parts, *rods])


def test_a_windowed_decoder_restricts_to_the_parts_in_reach_exactly(model):
    """With a window, ``attention_parts`` K becomes the most parts any point of the call
    has within R σ (at most K): a restriction that changes nothing, since the parts it
    drops get no weight. It shows as exact zeros where all parts gave e⁻⁸⁰-small weights."""
    shape, points = _many_parts(), _points(2000, seed=3)
    full = EagerBackend(model, device="cpu", attention_parts=0)
    near = EagerBackend(model, device="cpu", attention_parts=8)
    full_logits, full_attention = full.occupancy(full.embed(shape), points, with_attention=True)
    near_logits, near_attention = near.occupancy(near.embed(shape), points, with_attention=True)
    assert np.abs(near_logits - full_logits).max() <= 1e-5
    assert np.abs(near_attention - full_attention).max() <= 1e-6
    dropped = (near_attention == 0.0) & (full_attention > 0.0)
    assert dropped.sum() > points.shape[0]  # the restriction ran: it dropped parts
    scripted = TorchScriptBackend(model, device="cpu", attention_parts=8)
    script_logits, _ = scripted.occupancy(scripted.embed(shape), points)
    assert np.abs(script_logits - near_logits).max() <= PARITY_ATOL


@pytest.mark.parametrize("kept", [1, 2, 3])
def test_mixing_few_parts_by_multiply_adds_equals_the_batched_product(kept):
    """Below MIX_LOOP_PARTS kept parts the local features are mixed by one multiply-add
    per part (torch's batched product is slow there); both give the same output."""
    torch.manual_seed(kept)
    layer = MultiHeadAttention(16, 24, 4, distance_bias=True, local_dim=9, window=WINDOW).eval()
    queries, keys = torch.randn(1, 300, 16), torch.randn(1, 7, 24)
    valid = torch.ones(1, 7, dtype=torch.bool)
    selected = torch.stack([torch.randperm(7)[:kept] for _ in range(300)])[None]
    distance = torch.rand(1, 300, kept) * WINDOW**2
    local = torch.randn(1, 300, kept, 9)
    with torch.no_grad():
        looped = layer(queries, keys, valid, distance, local, selected)
        layer.mix_loop_parts = 0
        product = layer(queries, keys, valid, distance, local, selected)
    torch.testing.assert_close(looped[0], product[0], atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(looped[1], product[1])
