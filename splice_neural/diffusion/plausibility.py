"""How plausible the diffusion model finds each part of a shape, for a refine that keeps
what is already good.

A part's *residual* is how far the model's clean-token prediction lands from the part's
own size and orientation after the set is noised to a low level ``t`` (mean squared
error over the radii and rotation columns, averaged over a few seeded noise draws). The
model predicts the parts of a shape like its training shapes well and a squashed or
stretched part badly. The centre is left out: the bundled model denoises centres no
better than the noise it is given (``benchmarks/diffusion_components.py``), so its
centre error says little about the part.

:func:`plausible_parts` names the parts whose residual stays at or below
:data:`~splice_neural.diffusion_defaults.PLAUSIBLE_RESIDUAL`; ``refine_shape(...,
keep_plausible=True)`` holds them whole and refines the rest.
"""

from __future__ import annotations

import numpy as np
import torch

from splice_core.shape import PartShape
from splice_neural.diffusion.conditioning import generator_for, shape_category, slot_tensor
from splice_neural.diffusion.model import DiffusionModel
from splice_neural.diffusion.rescale import token_layout
from splice_neural.diffusion.tokens import shape_slots
from splice_neural.diffusion_defaults import PLAUSIBLE_PROBE_DRAWS, PLAUSIBLE_PROBE_T, PLAUSIBLE_RESIDUAL


@torch.no_grad()
def part_residuals(
    model: DiffusionModel,
    shape: PartShape,
    t: int = PLAUSIBLE_PROBE_T,
    draws: int = PLAUSIBLE_PROBE_DRAWS,
    seed: int = 0,
) -> np.ndarray:
    """(n_valid,) float64 residual of each valid part, in ``shape.valid_indices`` order
    (see the module docstring); the same inputs and seed give the same numbers."""
    config = model.config
    n = shape.n_valid
    if n == 0:
        return np.zeros(0)
    z, g, valid = shape_slots(shape, config.max_parts, config.latent_dim)
    x0 = slot_tensor(model, z, g, valid)[None].expand(draws, -1, -1).contiguous()
    noise = torch.randn(x0.shape, generator=generator_for(seed), dtype=x0.dtype)
    steps = torch.full((draws,), int(t), dtype=torch.long)
    x_t = model.schedule.q_sample(x0, steps, noise)
    was_training = model.training
    model.eval()
    try:
        x0_hat, _ = model.predict(x_t, steps, shape_category(model, shape, draws))
    finally:
        model.train(was_training)
    layout = token_layout(config.latent_dim)
    error = (x0_hat - x0)[:, :n] ** 2
    columns = torch.cat([error[..., layout["radii"]], error[..., layout["rotation"]]], dim=-1)
    return columns.mean(dim=(0, 2)).double().numpy()


def plausible_parts(
    model: DiffusionModel, shape: PartShape, threshold: float = PLAUSIBLE_RESIDUAL, seed: int = 0
) -> tuple[int, ...]:
    """Indices (into ``shape.parts``) of the valid parts whose residual is at most ``threshold``."""
    residuals = part_residuals(model, shape, seed=seed)
    return tuple(index for index, r in zip(shape.valid_indices, residuals, strict=True) if r <= threshold)
