"""The DDPM noise schedule (linear betas) and the forward process ``q(x_t | x_0)``.

Timesteps are indexed ``0..T``: ``t = 0`` is clean data (``alpha_bar[0] = 1``) and step
``t >= 1`` has ``alpha_bar[t] = prod_{s<=t} (1 - beta_s)`` with ``beta`` linear from
``beta_start`` (t = 1) to ``beta_end`` (t = T). The denoiser is only asked about
``t >= 1``.
"""

from __future__ import annotations

import attrs
import torch

from splice_core.errors import InvalidValueError
from splice_neural.diffusion.config import PREDICTIONS, DiffusionConfig


@attrs.frozen(eq=False)
class NoiseSchedule:
    """Linear-beta DDPM schedule.

    Attributes:
        betas: (T + 1,) float64, ``betas[0] = 0``.
        alpha_bar: (T + 1,) float64 cumulative products, ``alpha_bar[0] = 1``.
    """

    betas: torch.Tensor
    alpha_bar: torch.Tensor

    @classmethod
    def linear(cls, steps: int = 1000, beta_start: float = 1e-4, beta_end: float = 0.02) -> NoiseSchedule:
        """The standard schedule of Ho et al. (1000 steps, 1e-4 .. 0.02)."""
        ramp = torch.linspace(beta_start, beta_end, steps, dtype=torch.float64)
        betas = torch.cat([torch.zeros(1, dtype=torch.float64), ramp])
        return cls(betas=betas, alpha_bar=torch.cumprod(1.0 - betas, dim=0))

    @classmethod
    def from_config(cls, config: DiffusionConfig) -> NoiseSchedule:
        return cls.linear(config.train_steps, config.beta_start, config.beta_end)

    @property
    def steps(self) -> int:
        """``T``, the number of noising steps."""
        return len(self.betas) - 1

    def check_step(self, t: int, name: str = "t") -> int:
        """``t`` as an int in ``0..T``, or ``ValueError`` naming ``name``."""
        if isinstance(t, bool) or int(t) != t or not 0 <= int(t) <= self.steps:
            raise InvalidValueError(f"{name} must be an integer in 0..{self.steps}, got {t!r}")
        return int(t)

    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """Noise clean tokens to step ``t``: ``sqrt(ab_t) x0 + sqrt(1 - ab_t) noise``.

        Args:
            x0: (B, P, D) clean tokens.
            t: (B,) int64 steps in ``0..T``.
            noise: (B, P, D) standard normal noise.
        Returns:
            (B, P, D) in ``x0``'s dtype.
        """
        ab = self.alpha_bar.to(x0.device)[t].to(x0.dtype)[:, None, None]
        return ab.sqrt() * x0 + (1.0 - ab).sqrt() * noise

    def ddim_timesteps(self, t_start: int, steps: int) -> list[int]:
        """Descending steps ``t_start = τ_1 > ... > τ_k >= 1`` (about evenly spaced) a DDIM
        sampler visits, ``k = min(steps, t_start)``; empty when ``t_start == 0``."""
        t_start = self.check_step(t_start, "t_start")
        if t_start == 0:
            return []
        if steps < 1:
            raise InvalidValueError(f"steps must be >= 1, got {steps}")
        count = min(int(steps), t_start)
        grid = torch.linspace(t_start, 1, count, dtype=torch.float64).round().long().tolist()
        return sorted(set(grid), reverse=True)


def _preconditioning(ab: torch.Tensor | float, rms: torch.Tensor):
    """``(c_in, c_skip, c_out)`` for data of scale ``rms`` (D,) at ``alpha_bar = ab``.

    With ``x_t = a x0 + b eps`` (``a = sqrt(ab)``, ``b = sqrt(1 - ab)``) and data of RMS
    ``s``: ``c_skip x_t`` is the linear least-squares estimate of ``x0``, ``c_out`` the RMS
    of its error and ``c_in`` makes the network's input unit-variance.
    """
    a, b = ab**0.5, (1.0 - ab) ** 0.5
    spread = (a * a * rms * rms + b * b) ** 0.5
    return 1.0 / spread, a * rms * rms / (spread * spread), rms * b / spread


def network_input(prediction: str, x_t: torch.Tensor, ab: torch.Tensor | float, rms: torch.Tensor | None):
    """What the network is fed for ``x_t`` (B, P, D): ``x_t`` itself, or ``c_in x_t`` when preconditioned."""
    if prediction != "preconditioned":
        return x_t
    return _preconditioning(ab, rms)[0] * x_t


def clean_and_noise(
    prediction: str,
    output: torch.Tensor,
    x_t: torch.Tensor,
    ab: torch.Tensor | float,
    rms: torch.Tensor | None = None,
):
    """The denoiser's ``output`` turned into ``(x0_hat, eps_hat)``, both (B, P, D).

    Args:
        prediction: the model's parameterisation (``epsilon``, ``x0``, ``v`` or ``preconditioned``).
        output: (B, P, D) what the denoiser returned for ``x_t``.
        x_t: (B, P, D) the noised tokens it saw.
        ab: ``alpha_bar[t]``, a float or a tensor broadcastable to (B, P, D).
        rms: (D,) data scale per column (``preconditioned`` only).
    """
    signal, noise = ab**0.5, (1.0 - ab) ** 0.5
    if prediction == "epsilon":
        return (x_t - noise * output) / signal, output
    if prediction == "x0":
        return output, (x_t - signal * output) / noise
    if prediction == "v":
        return signal * x_t - noise * output, noise * x_t + signal * output
    if prediction == "preconditioned":
        _, skip, out = _preconditioning(ab, rms)
        x0 = skip * x_t + out * output
        return x0, (x_t - signal * x0) / noise
    raise InvalidValueError(f"unknown prediction {prediction!r} ({', '.join(PREDICTIONS)})")


def training_target(
    prediction: str, x0: torch.Tensor, noise: torch.Tensor, ab: torch.Tensor, rms: torch.Tensor | None = None
) -> torch.Tensor:
    """What the denoiser should output for ``x_t = sqrt(ab) x0 + sqrt(1 - ab) noise``: (B, P, D)."""
    if prediction == "epsilon":
        return noise
    if prediction == "x0":
        return x0
    if prediction == "v":
        return ab.sqrt() * noise - (1.0 - ab).sqrt() * x0
    if prediction == "preconditioned":
        _, skip, out = _preconditioning(ab, rms)
        x_t = ab.sqrt() * x0 + (1.0 - ab).sqrt() * noise
        return (x0 - skip * x_t) / out
    raise InvalidValueError(f"unknown prediction {prediction!r} ({', '.join(PREDICTIONS)})")
