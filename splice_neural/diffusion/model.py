"""``DiffusionModel``: the denoiser with its config, noise schedule and token rescaling.

This is the object ops and the generation API take (``ctx.services["diffusion"]``); it
follows the core's :class:`splice_core.diffusion_service.DiffusionService` protocol.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from splice_core.errors import InvalidValueError
from splice_core.shape import PartShape
from splice_neural.diffusion.config import DiffusionConfig
from splice_neural.diffusion.denoiser import PartSetDenoiser
from splice_neural.diffusion.rescale import TokenScaling
from splice_neural.diffusion.schedule import NoiseSchedule, clean_and_noise, network_input


class DiffusionModel(nn.Module):
    """Latent diffusion over part sets.

    Attributes:
        config: the :class:`DiffusionConfig` it was built from.
        denoiser: :class:`PartSetDenoiser`.
        schedule: :class:`NoiseSchedule` (not a parameter; rebuilt from the config).
        scaling: :class:`TokenScaling` (from the config).
    """

    def __init__(self, config: DiffusionConfig) -> None:
        super().__init__()
        self.config = config
        self.denoiser = PartSetDenoiser(config)
        self.schedule = NoiseSchedule.from_config(config)
        self.scaling = TokenScaling.from_config(config)
        if config.prediction == "preconditioned" and config.token_rms is None:
            raise InvalidValueError("the preconditioned parameterisation needs DiffusionConfig.token_rms")
        # Per-column data scale (D,); derived from the config, so not part of the weights.
        self.register_buffer("token_rms", self.scaling.column_values(config.token_rms), persistent=False)

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    def forward(self, x_t: torch.Tensor, t: torch.Tensor, category: torch.Tensor | None = None) -> torch.Tensor:
        """The denoiser's raw output (noise, clean tokens or v, see ``config.prediction``):
        x_t (B, P, D) float32, t (B,) int64, category (B,) int64 embedding rows or None -> (B, P, D)."""
        ab = self.schedule.alpha_bar.to(x_t.device)[t].to(x_t.dtype)[:, None, None]
        return self.denoiser(network_input(self.config.prediction, x_t, ab, self.token_rms), t, category)

    def predict(
        self, x_t: torch.Tensor, t: torch.Tensor, category: torch.Tensor | None = None, guidance: float = 1.0
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(x0_hat, eps_hat)``, both (B, P, D), for x_t (B, P, D) at steps t (B,) int64,
        whatever the denoiser's parameterisation (``config.prediction``).

        ``guidance`` is the classifier-free guidance scale ``w`` for a category: the output
        is ``u + w (c - u)`` with ``c`` the output for ``category`` and ``u`` the one for
        "any category" (training drops the category for a share of its sets, so the model
        has both). 1 (or no category) is the conditional output alone. Every
        parameterisation is linear in the output, so guiding it guides ``x0`` and ``eps``.
        """
        ab = self.schedule.alpha_bar.to(x_t.device)[t].to(x_t.dtype)[:, None, None]
        if category is None or guidance == 1.0:
            output = self(x_t, t, category)
        else:
            any_row = torch.full_like(category, self.config.category_index(None))
            both = self(torch.cat([x_t, x_t]), torch.cat([t, t]), torch.cat([category, any_row]))
            conditional, unconditional = both.chunk(2)
            output = unconditional + guidance * (conditional - unconditional)
        return clean_and_noise(self.config.prediction, output, x_t, ab, self.token_rms)

    def category_tensor(self, category: str | None, n: int) -> torch.Tensor | None:
        """(n,) int64 embedding rows for ``category`` (None -> None: "any category")."""
        if category is None:
            return None
        return torch.full((n,), self.config.category_index(category), dtype=torch.long)

    # --- the core's DiffusionService protocol (what the refine and vary ops call) ----------

    def refine(
        self,
        shape: PartShape,
        t: int,
        steps: int | None = None,
        keep_positions: bool = False,
        keep_parts: Sequence[int] = (),
        seed: int = 0,
        eta: float = 1.0,
        keep_poses: bool = False,
        keep_plausible: bool = False,
    ) -> PartShape:
        """:func:`splice_neural.diffusion.refine.refine_shape` with this model."""
        from splice_neural.diffusion.refine import refine_shape

        return refine_shape(
            self,
            shape,
            t=t,
            steps=steps,
            keep_positions=keep_positions,
            keep_parts=keep_parts,
            seed=seed,
            eta=eta,
            keep_poses=keep_poses,
            keep_plausible=keep_plausible,
        )

    def vary(self, shape: PartShape, parts: Sequence[int], seed: int = 0, steps: int = 50) -> PartShape:
        """:func:`splice_neural.diffusion.generate.vary_parts` with this model."""
        from splice_neural.diffusion.generate import vary_parts

        return vary_parts(self, shape, parts, seed=seed, steps=steps)

    def parameter_bytes(self) -> int:
        """Size of the float32 weights in bytes (the safetensors payload, roughly)."""
        return sum(p.numel() for p in self.parameters()) * 4
