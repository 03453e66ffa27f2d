import pytest
import torch

from splice_neural.diffusion import Known, ddim_sample, noise_tokens
from splice_neural.diffusion.config import PREDICTIONS
from splice_neural.diffusion.schedule import clean_and_noise, training_target


def test_ddim_from_t0_returns_the_input(model):
    x = torch.randn(2, model.config.max_parts, model.config.token_dim)
    out = ddim_sample(model, x, 0, 10, torch.Generator().manual_seed(0))
    assert torch.equal(out, x)
    assert torch.equal(noise_tokens(model, x, 0, torch.Generator()), x)


def test_known_entries_are_imposed_exactly(model):
    shape = (1, model.config.max_parts, model.config.token_dim)
    values = torch.randn(shape)
    mask = torch.zeros(shape, dtype=torch.bool)
    mask[:, :3] = True
    mask[:, :, 0] = True
    generator = torch.Generator().manual_seed(1)
    out = ddim_sample(
        model, torch.randn(shape, generator=generator), 50, 5, generator, eta=1.0, known=Known(values, mask)
    )
    assert torch.equal(out[mask], values[mask])
    assert not torch.equal(out[~mask], values[~mask])


def test_deterministic_given_the_generator(model):
    shape = (2, model.config.max_parts, model.config.token_dim)
    runs = []
    for _ in range(2):
        generator = torch.Generator().manual_seed(5)
        x = torch.randn(shape, generator=generator)
        runs.append(ddim_sample(model, x, 1000, 8, generator, eta=0.5, resample=2))
    assert torch.equal(runs[0], runs[1])
    assert torch.isfinite(runs[0]).all()


class _Oracle(torch.nn.Module):
    """The exact denoiser, in a given parameterisation, for a data set of one point ``x0``."""

    def __init__(self, model, x0, prediction="epsilon"):
        super().__init__()
        self.schedule = model.schedule
        self.x0 = x0
        self.prediction = prediction
        self.rms = torch.full((x0.shape[-1],), 0.5)

    def forward(self, x, t, category=None):
        ab = self.schedule.alpha_bar[t].to(x.dtype)[:, None, None]
        eps = (x - ab.sqrt() * self.x0) / (1.0 - ab).sqrt()
        return training_target(self.prediction, self.x0.expand_as(x), eps, ab, self.rms)

    def predict(self, x, t, category=None):
        ab = self.schedule.alpha_bar[t].to(x.dtype)[:, None, None]
        return clean_and_noise(self.prediction, self(x, t), x, ab, self.rms)


@pytest.mark.parametrize("prediction", PREDICTIONS)
def test_sampler_update_recovers_the_data_with_an_exact_denoiser(model, prediction):
    x0 = torch.randn(1, model.config.max_parts, model.config.token_dim)
    oracle = _Oracle(model, x0, prediction)
    generator = torch.Generator().manual_seed(0)
    for t_start, steps, eta in ((1000, 20, 0.0), (1000, 50, 1.0), (100, 100, 1.0), (30, 7, 0.3)):
        x_t = noise_tokens(oracle, x0, t_start, generator)
        out = ddim_sample(oracle, x_t, t_start, steps, generator, eta=eta)
        assert torch.allclose(out, x0, atol=1e-4), (t_start, steps, eta)
