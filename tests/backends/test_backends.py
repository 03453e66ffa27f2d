import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_backends.device import choose_device
from splice_backends.eager import EagerBackend
from splice_backends.torchscript import TorchScriptBackend
from splice_core import Editor, InvalidValueError, PluginRegistry
from splice_core.backend import PARITY_ATOL, DecoderBackend
from tests.strategies import DIM_Z, shapes
from tests.tiny_models import tiny_model


@pytest.fixture(scope="module")
def model():
    return tiny_model(latent_dim=DIM_Z)


@pytest.fixture(scope="module")
def backends(model):
    return EagerBackend(model, device="cpu"), TorchScriptBackend(model, device="cpu")


def points(n=500, seed=0):
    return np.random.default_rng(seed).uniform(-0.6, 0.6, (n, 3)).astype(np.float32)


@settings(max_examples=15)
@given(shapes(min_parts=1, max_parts=6), st.integers(0, 1000))
def test_torchscript_matches_eager(backends, shape, seed):
    eager, scripted = backends
    pts = points(300, seed)
    a_logits, a_att = eager.occupancy(eager.embed(shape), pts, with_attention=True)
    b_logits, b_att = scripted.occupancy(scripted.embed(shape), pts, with_attention=True)
    assert np.abs(a_logits - b_logits).max() <= PARITY_ATOL
    assert np.abs(a_att - b_att).max() <= PARITY_ATOL


def test_backends_follow_the_protocol_and_are_registered(backends):
    assert all(isinstance(b, DecoderBackend) for b in backends)
    registry = PluginRegistry(autoload=False)
    assert set(registry.backends) >= {"eager", "torchscript", "proxy"}
    assert isinstance(registry.create_backend("eager", backends[0].model), EagerBackend)
    assert isinstance(registry.create_backend("torchscript", backends[0].model), TorchScriptBackend)
    assert isinstance(registry.create_backend("proxy"), DecoderBackend)


def test_batching_does_not_change_results(model):
    from tests.strategies import small_chair

    shape = small_chair()
    small = EagerBackend(model, device="cpu", batch_size=7)
    large = EagerBackend(model, device="cpu", batch_size=100000)
    np.testing.assert_allclose(
        small.occupancy(small.embed(shape), points())[0], large.occupancy(large.embed(shape), points())[0], atol=1e-5
    )


def test_padded_sizes_are_few_and_never_smaller():
    from splice_backends.torch_backend import padded_size

    assert [padded_size(n, 1024) for n in (1, 2, 3, 100, 128, 129, 1024, 1025, 5000, 8192)] == [
        1, 2, 4, 128, 128, 256, 1024, 2048, 5120, 8192,
    ]  # fmt: skip
    assert all(n <= padded_size(n, 1024) <= min(2 * n, n + 1023) for n in range(1, 9000))
    assert len({padded_size(n, 1024) for n in range(1, 8193)}) == 11 + 7  # 2**0..2**10, then 2048..8192
    assert padded_size(777, None) == 777


@settings(max_examples=10)
@given(shapes(min_parts=1, max_parts=6), st.integers(1, 1500))
def test_padding_calls_does_not_change_results(model, shape, count):
    pts = points(count, seed=count)
    plain = EagerBackend(model, device="cpu", call_bucket=None)
    padded = EagerBackend(model, device="cpu", batch_size=1000)  # a padded tail, and whole calls
    assert padded.call_bucket == 1024 and plain.call_bucket is None
    a_logits, a_att = plain.occupancy(plain.embed(shape), pts, with_attention=True)
    b_logits, b_att = padded.occupancy(padded.embed(shape), pts, with_attention=True)
    assert a_logits.shape == (count,) and a_att.shape == (count, len(shape))
    np.testing.assert_allclose(b_logits, a_logits, atol=1e-5)
    np.testing.assert_allclose(b_att, a_att, atol=1e-6)


def test_cache_reembeds_only_edited_parts_and_matches_a_fresh_backend(model):
    from tests.strategies import small_chair

    backend = EagerBackend(model, device="cpu")
    editor = Editor(small_chair(), registry=PluginRegistry(autoload=False))
    backend.embed(editor.shape)
    assert backend.embedded_parts == 4
    editor.apply("move", parts=2, offset=(0, 0.2, 0))
    moved = backend.occupancy(backend.embed(editor.shape), points())[0]
    assert backend.embedded_parts == 5  # only the moved leg
    fresh = EagerBackend(model, device="cpu")
    np.testing.assert_allclose(moved, fresh.occupancy(fresh.embed(editor.shape), points())[0], atol=1e-5)
    editor.undo()
    backend.embed(editor.shape)
    assert backend.embedded_parts == 5  # the original leg is still cached


def test_whole_shape_cache_when_parts_mix(model):
    from tests.strategies import small_chair

    mixing = EagerBackend(tiny_model(latent_dim=DIM_Z, part_self_attention_layers=1), device="cpu")
    shape = small_chair()
    before = mixing.occupancy(mixing.embed(shape), points())[0]
    mixing.embed(shape)
    assert mixing.embedded_parts == 4
    edited = Editor(shape, registry=PluginRegistry(autoload=False))
    edited.apply("move", parts=2, offset=(0, 0.2, 0))
    after = mixing.occupancy(mixing.embed(edited.shape), points())[0]
    assert mixing.embedded_parts == 8  # everything re-embedded: each h_i sees all parts
    assert not np.allclose(before, after)


def test_attention_maps_to_shape_parts_and_skips_deleted(backends):
    from tests.strategies import small_chair

    eager, _ = backends
    editor = Editor(small_chair(), registry=PluginRegistry(autoload=False))
    editor.apply("delete", parts=1)
    _, attention = eager.occupancy(eager.embed(editor.shape), points(), with_attention=True)
    assert attention.shape == (500, 4)
    assert np.all(attention[:, 1] == 0)
    np.testing.assert_allclose(attention.sum(axis=1), 1.0, atol=1e-5)
    editor.apply("delete", parts="*")
    logits, attention = eager.occupancy(eager.embed(editor.shape), points(), with_attention=True)
    assert np.all(logits < 0) and np.all(attention == 0)


def test_bad_points_are_rejected(backends):
    from tests.strategies import small_chair

    eager, _ = backends
    embedding = eager.embed(small_chair())
    with pytest.raises(InvalidValueError, match=r"points must be \(N, 3\)"):
        eager.occupancy(embedding, np.zeros((4, 2)))
    with pytest.raises(InvalidValueError, match="NaN"):
        eager.occupancy(embedding, np.full((4, 3), np.nan))


def test_device_choice():
    assert choose_device("cpu").type == "cpu"
    assert choose_device(None).type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="CUDA is not available"):
            choose_device("cuda")


def test_bf16_autocast_stays_close(model):
    from tests.strategies import small_chair

    fp32 = EagerBackend(model, device="cpu")
    bf16 = EagerBackend(model, device="cpu", autocast_bf16=True)
    a = fp32.occupancy(fp32.embed(small_chair()), points())[0]
    b = bf16.occupancy(bf16.embed(small_chair()), points())[0]
    assert np.abs(a - b).max() < 0.1 * max(1.0, np.abs(a).max())
