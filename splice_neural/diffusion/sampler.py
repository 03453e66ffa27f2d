"""DDIM sampling with RePaint-style inpainting of known token components.

One loop serves every use: random generation (start from pure noise at ``t = T``),
refinement (noise clean tokens to ``t`` and denoise from there) and conditional
generation (a :class:`Known` mask of token entries that are replaced, at every step, by
the known clean values noised to that step — RePaint's replacement, with optional
resampling jumps).

``eta = 0`` is deterministic DDIM; ``eta = 1`` with one step per timestep is ancestral
DDPM sampling.
"""

from __future__ import annotations

import attrs
import torch

from splice_core.errors import InvalidValueError
from splice_neural.diffusion.model import DiffusionModel


@attrs.frozen(eq=False)
class Known:
    """Token entries fixed during sampling.

    Attributes:
        values: (B, P, D) clean (rescaled) tokens; only entries under ``mask`` are read.
        mask: (B, P, D) bool, True where the value is known.
    """

    values: torch.Tensor
    mask: torch.Tensor

    def __attrs_post_init__(self) -> None:
        if self.values.shape != self.mask.shape or self.mask.dtype != torch.bool:
            raise InvalidValueError(
                f"Known: values {tuple(self.values.shape)} and bool mask {tuple(self.mask.shape)} differ"
            )

    def impose(self, x: torch.Tensor, t: int, model: DiffusionModel, generator: torch.Generator) -> torch.Tensor:
        """Replace the known entries of ``x`` (at step ``t``) by the known values noised to ``t``."""
        if t == 0:
            noised = self.values
        else:
            noise = torch.randn(x.shape, generator=generator, dtype=x.dtype)
            steps = torch.full((x.shape[0],), t, dtype=torch.long)
            noised = model.schedule.q_sample(self.values, steps, noise)
        return torch.where(self.mask, noised, x)


def noise_tokens(model: DiffusionModel, x0: torch.Tensor, t: int, generator: torch.Generator) -> torch.Tensor:
    """Sample ``q(x_t | x_0)``: x0 (B, P, D) -> x_t (B, P, D); ``t = 0`` returns ``x0``."""
    t = model.schedule.check_step(t)
    if t == 0:
        return x0.clone()
    noise = torch.randn(x0.shape, generator=generator, dtype=x0.dtype)
    return model.schedule.q_sample(x0, torch.full((x0.shape[0],), t, dtype=torch.long), noise)


def _renoise(x: torch.Tensor, ab_from: float, ab_to: float, generator: torch.Generator) -> torch.Tensor:
    """Sample ``q(x_to | x_from)`` for ``ab_to <= ab_from`` (a RePaint jump back up)."""
    ratio = ab_to / ab_from
    noise = torch.randn(x.shape, generator=generator, dtype=x.dtype)
    return ratio**0.5 * x + (1.0 - ratio) ** 0.5 * noise


@torch.no_grad()
def ddim_sample(
    model: DiffusionModel,
    x_t: torch.Tensor,
    t_start: int,
    steps: int,
    generator: torch.Generator,
    eta: float = 0.0,
    known: Known | None = None,
    resample: int = 1,
    category: torch.Tensor | None = None,
    guidance: float = 1.0,
) -> torch.Tensor:
    """Denoise ``x_t`` from step ``t_start`` to clean tokens.

    Args:
        model: the diffusion model (its denoiser runs in eval mode).
        x_t: (B, P, D) tokens at noise level ``t_start``.
        t_start: 0..T; 0 returns ``x_t`` unchanged (with known entries imposed).
        steps: DDIM steps (at most ``t_start``; evenly spaced).
        generator: the only source of randomness.
        eta: DDIM stochasticity (0 deterministic, 1 DDPM-like).
        known: entries to keep (RePaint replacement at every step).
        resample: RePaint repeats per step (1 = none): after a step, jump back up and redo it.
        category: (B,) int64 category embedding rows (None: "any category").
        guidance: classifier-free guidance scale for ``category`` (1: none; see
            :meth:`DiffusionModel.predict`); each step then runs the denoiser twice.
    Returns:
        (B, P, D) float32 clean tokens.
    """
    if resample < 1:
        raise InvalidValueError(f"resample must be >= 1, got {resample}")
    if eta < 0:
        raise InvalidValueError(f"eta must be >= 0, got {eta}")
    schedule = model.schedule
    was_training = model.training
    model.eval()
    x = x_t.to(torch.float32).clone()
    taus = schedule.ddim_timesteps(t_start, steps)
    alpha_bar = schedule.alpha_bar
    try:
        for index, tau in enumerate(taus):
            prev = taus[index + 1] if index + 1 < len(taus) else 0
            ab_t, ab_prev = float(alpha_bar[tau]), float(alpha_bar[prev])
            for repeat in range(resample):
                if known is not None:
                    x = known.impose(x, tau, model, generator)
                steps_now = torch.full((x.shape[0],), tau, dtype=torch.long)
                if guidance == 1.0:  # the plain call, which any predict(x, t, category) takes
                    x0_hat, eps = model.predict(x, steps_now, category)
                else:
                    x0_hat, eps = model.predict(x, steps_now, category, guidance)
                sigma = eta * ((1.0 - ab_prev) / (1.0 - ab_t) * (1.0 - ab_t / ab_prev)) ** 0.5
                direction = max(1.0 - ab_prev - sigma**2, 0.0) ** 0.5 * eps
                x_prev = ab_prev**0.5 * x0_hat + direction
                if sigma > 0:
                    x_prev = x_prev + sigma * torch.randn(x.shape, generator=generator, dtype=x.dtype)
                if repeat + 1 < resample and prev > 0:
                    if known is not None:
                        x_prev = known.impose(x_prev, prev, model, generator)
                    x = _renoise(x_prev, ab_prev, ab_t, generator)
                else:
                    x = x_prev
                    break
    finally:
        model.train(was_training)
    if known is not None:
        x = known.impose(x, 0, model, generator)
    return x
