"""DiffusionConfig.pair_bias: attention biases from the parts' relative positions."""

import attrs
import pytest
import torch

from splice_core.errors import InvalidValueError
from splice_neural.diffusion import DiffusionModel, DiffusionTrainConfig, load_diffusion, train_diffusion
from tests.diffusion.diffusion_helpers import random_tiny_model, tiny_config

FAST = DiffusionTrainConfig(batch_size=8, learning_rate=3e-3, warmup_steps=2, log_every=10, threads=1)


def _extended(model: DiffusionModel) -> DiffusionModel:
    extended = DiffusionModel(attrs.evolve(model.config, pair_bias=True))
    missing, unexpected = extended.load_state_dict(model.state_dict(), strict=False)
    assert not unexpected and all(key.startswith("denoiser.pair_bias.") for key in missing)
    return extended.eval()


def _inputs(model, seed=0):
    generator = torch.Generator().manual_seed(seed)
    x = torch.randn(2, model.config.max_parts, model.config.token_dim, generator=generator)
    return x, torch.tensor([3, 700])


def test_a_model_extended_with_the_bias_starts_as_the_one_it_came_from():
    model = random_tiny_model().eval()
    extended = _extended(model)
    x, t = _inputs(model)
    with torch.no_grad():
        assert torch.equal(model(x, t), extended(x, t))


def test_the_bias_depends_on_relative_positions_and_keeps_the_set_a_set():
    model = _extended(random_tiny_model())
    with torch.no_grad():
        for parameter in model.denoiser.pair_bias.mlp[2].parameters():
            parameter.normal_(0.0, 0.5, generator=torch.Generator().manual_seed(1))
    x, t = _inputs(model)
    center = model.scaling.layout["center"]
    with torch.no_grad():
        out = model(x, t)
        permutation = torch.randperm(x.shape[1], generator=torch.Generator().manual_seed(2))
        torch.testing.assert_close(model(x[:, permutation], t), out[:, permutation], atol=1e-5, rtol=1e-5)
        moved = x.clone()
        moved[:, 0, center] += 1.0  # one part moves relative to the others
        assert not torch.allclose(model(moved, t)[:, 1:], out[:, 1:], atol=1e-4)


def test_a_fine_tune_can_add_the_bias_but_not_drop_it(tmp_path, chairs):
    source = tmp_path / "source"
    train_diffusion(chairs, tiny_config(z_std=None), source, seed=1, train_config=FAST, max_steps=2, progress=False)
    with_bias = attrs.evolve(tiny_config(z_std=None), pair_bias=True)
    result = train_diffusion(
        chairs, with_bias, tmp_path / "tuned", seed=1, train_config=FAST, max_steps=2, progress=False, init_from=source
    )
    tuned = load_diffusion(result.directory)
    assert tuned.config.pair_bias and tuned.config.z_std == load_diffusion(source).config.z_std
    assert tuned.denoiser.pair_bias.mlp[2].weight.abs().sum() > 0  # it trained
    with pytest.raises(InvalidValueError, match="pair_bias"):
        train_diffusion(
            chairs,
            tiny_config(z_std=None),
            tmp_path / "dropped",
            seed=1,
            train_config=FAST,
            max_steps=1,
            progress=False,
            init_from=result.directory,
        )
