"""Denoiser parameterisations, the padding weight and category conditioning."""

import attrs
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_core.errors import InvalidValueError
from splice_neural.diffusion import DiffusionTrainConfig, generate_shapes, load_diffusion, train_diffusion
from splice_neural.diffusion.config import PREDICTIONS
from splice_neural.diffusion.rescale import token_layout
from splice_neural.diffusion.schedule import clean_and_noise, network_input, training_target
from splice_neural.diffusion.train import diffusion_loss, shape_categories, training_tokens
from tests.diffusion.diffusion_helpers import random_tiny_model, tiny_config

FAST = DiffusionTrainConfig(batch_size=8, learning_rate=3e-3, warmup_steps=5, log_every=10, threads=1)
RMS = {"valid": 1.0, "center": 0.8, "radii": 0.4, "rotation": 0.6, "z": 0.09}


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(PREDICTIONS), st.integers(1, 1000), st.integers(0, 2**31 - 1))
def test_the_exact_target_gives_back_the_clean_tokens_and_the_noise(prediction, t, seed):
    model = random_tiny_model(prediction=prediction, token_rms=RMS)
    generator = torch.Generator().manual_seed(seed)
    shape = (2, model.config.max_parts, model.config.token_dim)
    x0, noise = torch.randn(shape, generator=generator), torch.randn(shape, generator=generator)
    ab = model.schedule.alpha_bar[t].to(torch.float32)
    x_t = ab.sqrt() * x0 + (1 - ab).sqrt() * noise
    target = training_target(prediction, x0, noise, ab, model.token_rms)
    x0_hat, eps_hat = clean_and_noise(prediction, target, x_t, ab, model.token_rms)
    assert torch.allclose(x0_hat, x0, atol=2e-3) and torch.allclose(eps_hat, noise, atol=2e-3)


def test_preconditioning_feeds_unit_scale_inputs():
    model = random_tiny_model(prediction="preconditioned", token_rms=RMS)
    generator = torch.Generator().manual_seed(0)
    shape = (4000, 1, model.config.token_dim)
    x0 = torch.randn(shape, generator=generator) * model.token_rms
    for t in (1, 100, 1000):
        ab = model.schedule.alpha_bar[t].to(torch.float32)
        x_t = ab.sqrt() * x0 + (1 - ab).sqrt() * torch.randn(shape, generator=generator)
        std = network_input("preconditioned", x_t, ab, model.token_rms).std(dim=0)
        assert torch.allclose(std, torch.ones_like(std), atol=0.08), t


def test_preconditioned_needs_the_data_scale():
    with pytest.raises(InvalidValueError, match="token_rms"):
        random_tiny_model(prediction="preconditioned")
    with pytest.raises(InvalidValueError, match="token_rms"):
        tiny_config(token_rms={"valid": 1.0})


def test_training_measures_the_data_scale(tmp_path, chairs):
    train_diffusion(
        chairs, tiny_config(prediction="preconditioned"), tmp_path, train_config=FAST, max_steps=3, progress=False
    )
    rms = load_diffusion(tmp_path).config.token_rms
    assert set(rms) == set(RMS) and all(value > 0 for value in rms.values())


class _FixedOutput(torch.nn.Module):
    """Returns one learnable output tensor whatever it is given (to read per-slot gradients)."""

    def __init__(self, model, shape):
        super().__init__()
        self.config, self.schedule, self.token_rms = model.config, model.schedule, model.token_rms
        self.scaling = model.scaling
        self.output = torch.nn.Parameter(torch.zeros(shape))

    def forward(self, x_t, t, category=None):
        return self.output


@pytest.mark.parametrize("weight", [0.0, 0.25, 1.0])
def test_padding_weight_scales_the_padding_gradient(chairs, weight):
    model = random_tiny_model()
    tokens, valid, _ = training_tokens(model, chairs[:4])
    stub = _FixedOutput(model, tokens.shape)
    diffusion_loss(stub, tokens, valid, torch.Generator().manual_seed(1), padding_weight=weight).backward()
    per_slot = stub.output.grad.abs().sum(dim=-1)
    assert (per_slot[valid] > 0).all()
    if weight == 0.0:
        assert (per_slot[~valid] == 0).all()
    else:
        assert (per_slot[~valid] > 0).all()


def test_pose_weight_scales_the_gaussian_columns_gradient_only(chairs):
    model = random_tiny_model()
    tokens, valid, _ = training_tokens(model, chairs[:4])
    layout = token_layout(model.config.latent_dim)
    grads = []
    for weight in (1.0, 10.0):
        stub = _FixedOutput(model, tokens.shape)
        diffusion_loss(stub, tokens, valid, torch.Generator().manual_seed(1), pose_weight=weight).backward()
        grads.append(stub.output.grad)
    # Same noise and t; only the normaliser and the Gaussian columns' weight differ.
    norm = (tokens.shape[-1] - 15 + 10 * 15) / tokens.shape[-1]
    gaussian, z = layout["gaussian"], layout["z"]
    torch.testing.assert_close(grads[1][..., gaussian] * norm, 10 * grads[0][..., gaussian])
    torch.testing.assert_close(grads[1][..., z] * norm, grads[0][..., z])


def _with_categories(chairs):
    names = ("chair", "table")
    return [c.with_metadata(category=names[i % 2]) for i, c in enumerate(chairs)]


def test_category_conditioning_trains_and_generates(tmp_path, chairs):
    shapes = _with_categories(chairs)
    assert shape_categories(shapes) == ("chair", "table")
    config = tiny_config(categories=shape_categories(shapes))
    train_diffusion(shapes, config, tmp_path, train_config=FAST, max_steps=30, progress=False)
    model = load_diffusion(tmp_path)
    assert model.config.categories == ("chair", "table")
    assert model.denoiser.category.weight.abs().sum() > 0  # the embedding learned something
    tables = generate_shapes(model, n=2, seed=3, steps=5, category="table")
    assert all(shape.metadata["category"] == "table" for shape in tables)
    assert generate_shapes(model, n=2, seed=3, steps=5, category="table") == tables
    anything = generate_shapes(model, n=2, seed=3, steps=5)
    assert [s.parts[0].z.tolist() for s in anything] != [s.parts[0].z.tolist() for s in tables]
    with pytest.raises(InvalidValueError, match="lamp.*chair, table"):
        generate_shapes(model, n=1, category="lamp")


def test_an_unconditional_model_refuses_a_category():
    with pytest.raises(InvalidValueError, match="unconditional"):
        generate_shapes(random_tiny_model(), n=1, steps=2, category="chair")


def test_categories_are_validated_and_serialised():
    with pytest.raises(InvalidValueError, match="distinct"):
        tiny_config(categories=("chair", "chair"))
    config = tiny_config(categories=("chair",), prediction="v")
    assert type(config).from_dict(config.to_dict()) == config
    assert attrs.evolve(config, categories=["a"]).categories == ("a",)
