import numpy as np
import pytest
import torch

from splice_neural.model.network import SpliceModel
from splice_neural.train.batch import build_batch
from splice_neural.train.objective import LOSS_NAMES, TrainingObjective
from splice_neural.train.synthetic_records import sample_box_points


@pytest.mark.parametrize("bf16", [False, True])
def test_losses_finite_and_all_parameters_get_gradients(tiny_train, records, bf16):
    config = tiny_train(augment={"ellipsoid_target_prob": 0.5})
    torch.manual_seed(0)
    objective = TrainingObjective(SpliceModel(config.model), config)
    batch = build_batch(records, np.random.default_rng(0), config, sample_box_points)
    noise = torch.randn(batch.valid.shape + (config.model.latent_dim,))
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        loss, components = objective.forward_batch(batch, noise)
    assert loss.dtype == torch.float32 and components.shape == (len(LOSS_NAMES),)
    assert torch.isfinite(components).all()
    loss.backward()
    for name, parameter in objective.named_parameters():
        assert parameter.grad is not None and torch.isfinite(parameter.grad).all(), name


def test_attention_guidance_switch(tiny_train, records):
    batch = build_batch(records, np.random.default_rng(0), tiny_train(), sample_box_points)
    totals = []
    for guidance in (True, False):
        config = tiny_train(attention_guidance=guidance)
        torch.manual_seed(0)
        objective = TrainingObjective(SpliceModel(config.model), config)
        loss, components = objective.forward_batch(batch)
        totals.append((loss.item(), components[LOSS_NAMES.index("attention")].item()))
    (with_total, attn), (without_total, _) = totals
    np.testing.assert_allclose(with_total - without_total, 0.1 * attn, rtol=1e-4)


def test_a_tiny_model_fits_one_shape(tiny_train, records):
    config = tiny_train(
        augment={"global_prob": 0.0, "part_edit_prob": 0.0, "part_drop_prob": 0.0, "part_copy_prob": 0.0},
        n_uniform=128,
        n_surface=128,
    )
    torch.manual_seed(0)
    objective = TrainingObjective(SpliceModel(config.model), config)
    optimizer = torch.optim.Adam(objective.parameters(), lr=1e-2)
    rng = np.random.default_rng(0)
    accuracy, occupancy = [], []
    for _ in range(80):
        batch = build_batch(records[:1], rng, config, sample_box_points)
        loss, components = objective.forward_batch(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        accuracy.append(components[LOSS_NAMES.index("accuracy")].item())
        occupancy.append(components[LOSS_NAMES.index("occupancy")].item())
    assert np.mean(accuracy[-10:]) > 0.8
    assert np.mean(occupancy[-10:]) < 0.6 * np.mean(occupancy[:3])
