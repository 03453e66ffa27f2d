"""The fine-tuning options of DiffusionTrainConfig: learning-rate decay and low-t draws."""

import math

import pytest
import torch

from splice_core.errors import InvalidValueError
from splice_neural.diffusion import DiffusionTrainConfig
from splice_neural.diffusion.train import draw_timesteps


def test_constant_rate_after_warm_up_by_default():
    config = DiffusionTrainConfig(learning_rate=1e-3, warmup_steps=10)
    assert config.learning_rate_at(0) == pytest.approx(1e-4)
    assert config.learning_rate_at(9) == pytest.approx(1e-3)
    assert config.learning_rate_at(10_000) == pytest.approx(1e-3)


def test_cosine_decay_ends_at_the_floor_and_stays():
    config = DiffusionTrainConfig(learning_rate=1e-3, warmup_steps=10, lr_decay_steps=100, lr_floor=0.1)
    rates = [config.learning_rate_at(step) for step in range(10, 111)]
    assert rates[0] == pytest.approx(1e-3)
    assert all(a >= b for a, b in zip(rates, rates[1:], strict=False))
    assert config.learning_rate_at(60) == pytest.approx(1e-3 * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi / 2))))
    assert config.learning_rate_at(110) == pytest.approx(1e-4)
    assert config.learning_rate_at(5000) == pytest.approx(1e-4)


def test_bad_options_are_refused():
    with pytest.raises((InvalidValueError, ValueError)):
        DiffusionTrainConfig(low_t_share=1.5)
    with pytest.raises((InvalidValueError, ValueError)):
        DiffusionTrainConfig(lr_decay_steps=0)
    with pytest.raises((InvalidValueError, ValueError)):
        DiffusionTrainConfig(lr_floor=-0.1)


def test_low_t_share_draws_low_steps():
    t = draw_timesteps(4000, 1000, torch.Generator().manual_seed(0), low_t_share=0.5, low_t_max=50)
    low = (t <= 50).float().mean().item()
    # half drawn from 1..50, and 5% of the uniform half lands there too
    assert 0.5 < low < 0.56
    assert int(t.min()) >= 1 and int(t.max()) <= 1000


def test_no_share_consumes_the_generator_as_a_plain_draw():
    plain = torch.randint(1, 1001, (64,), generator=torch.Generator().manual_seed(3))
    generator = torch.Generator().manual_seed(3)
    assert torch.equal(draw_timesteps(64, 1000, generator), plain)
    after = torch.Generator().manual_seed(3)
    torch.randint(1, 1001, (64,), generator=after)
    assert torch.equal(torch.rand(5, generator=generator), torch.rand(5, generator=after))


def test_every_draw_low_when_the_share_is_one():
    t = draw_timesteps(500, 1000, torch.Generator().manual_seed(1), low_t_share=1.0, low_t_max=7)
    assert int(t.max()) <= 7 and int(t.min()) >= 1
