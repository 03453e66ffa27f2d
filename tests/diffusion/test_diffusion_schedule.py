import pytest
import torch

from splice_neural.diffusion import DiffusionConfig, NoiseSchedule


def test_standard_linear_schedule():
    schedule = NoiseSchedule.from_config(DiffusionConfig())
    assert schedule.steps == 1000
    assert schedule.alpha_bar[0] == 1.0
    assert torch.isclose(schedule.betas[1], torch.tensor(1e-4, dtype=torch.float64))
    assert torch.isclose(schedule.betas[-1], torch.tensor(0.02, dtype=torch.float64))
    ab = schedule.alpha_bar[1:]
    assert torch.all(ab > 0) and torch.all(ab < 1)
    assert torch.all(ab[1:] < ab[:-1])
    assert float(ab[-1]) < 1e-4  # essentially pure noise at T


def test_ddim_timesteps():
    schedule = NoiseSchedule.linear()
    taus = schedule.ddim_timesteps(100, 10)
    assert taus[0] == 100 and taus[-1] == 1 and len(taus) == 10
    assert all(a > b for a, b in zip(taus, taus[1:], strict=False))
    assert schedule.ddim_timesteps(5, 50) == [5, 4, 3, 2, 1]
    assert schedule.ddim_timesteps(0, 10) == []
    with pytest.raises(ValueError, match="0..1000"):
        schedule.ddim_timesteps(1001, 10)


def test_q_sample_mixes_signal_and_noise():
    schedule = NoiseSchedule.linear()
    x0, noise = torch.ones(2, 3, 4), torch.zeros(2, 3, 4)
    out = schedule.q_sample(x0, torch.tensor([0, 1000]), noise)
    assert torch.equal(out[0], x0[0])
    assert float(out[1].abs().max()) < 1e-2
