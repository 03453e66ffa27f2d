import json

import torch
from safetensors.torch import load_file

from splice_neural.diffusion import DiffusionConfig, DiffusionModel, load_diffusion, save_diffusion
from splice_neural.diffusion.checkpoint import MAX_WEIGHTS_BYTES
from tests.diffusion.diffusion_helpers import random_tiny_model


def test_shapes_and_permutation_equivariance(model):
    x = torch.randn(2, model.config.max_parts, model.config.token_dim)
    t = torch.tensor([3, 700])
    with torch.no_grad():
        out = model(x, t)
        perm = torch.randperm(model.config.max_parts, generator=torch.Generator().manual_seed(0))
        out_perm = model(x[:, perm], t)
    assert out.shape == x.shape
    assert torch.allclose(out_perm, out[:, perm], atol=1e-5)


def test_fresh_model_predicts_zero_noise():
    fresh = DiffusionModel(DiffusionConfig(latent_dim=8, width=32, layers=1, heads=4))
    with torch.no_grad():
        out = fresh(torch.randn(1, 24, fresh.config.token_dim), torch.tensor([10]))
    assert torch.all(out == 0)


def test_default_size_fits_the_weight_budget():
    assert DiffusionModel(DiffusionConfig()).parameter_bytes() <= MAX_WEIGHTS_BYTES


def test_checkpoint_round_trip(tmp_path):
    model = random_tiny_model(seed=3)
    save_diffusion(model, tmp_path, metadata={"step": 7})
    document = json.loads((tmp_path / "config.json").read_text())
    assert document["format"] == "splice-diffusion" and document["metadata"] == {"step": 7}
    assert set(load_file(str(tmp_path / "weights.safetensors"))) == set(model.state_dict())
    loaded = load_diffusion(tmp_path)
    assert loaded.config == model.config and not loaded.training
    x = torch.randn(1, model.config.max_parts, model.config.token_dim)
    with torch.no_grad():
        assert torch.equal(loaded(x, torch.tensor([5])), model(x, torch.tensor([5])))
    assert not list(tmp_path.glob("*.tmp"))
