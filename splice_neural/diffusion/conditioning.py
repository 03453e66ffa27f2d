"""Plumbing shared by refinement and generation: seeds, slot tensors, masks, decoding.

Everything here converts between :mod:`splice_neural.diffusion.tokens` slot arrays and the
(1, P, D) float32 token tensors of :mod:`splice_neural.diffusion.sampler`.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import torch

from splice_core.gaussian import Gaussian
from splice_core.shape import PartShape
from splice_neural.diffusion.model import DiffusionModel
from splice_neural.diffusion.rescale import token_layout
from splice_neural.diffusion.tokens import parts_from_slots

#: Shape metadata key naming the category (written by ``splice data encode``).
CATEGORY_KEY = "category"


def generator_for(seed: int) -> torch.Generator:
    """A CPU ``torch.Generator`` seeded from any Python int (reduced mod 2**63)."""
    return torch.Generator(device="cpu").manual_seed(int(seed) % (2**63))


def slot_tensor(model: DiffusionModel, z: np.ndarray, g: np.ndarray, valid: np.ndarray) -> torch.Tensor:
    """Slot arrays z (..., P, Z), g (..., P, 15), valid (..., P) -> rescaled tokens float32 (..., P, D)."""
    return torch.from_numpy(model.scaling.to_tokens(z, g, valid)).to(torch.float32)


def column_mask(model: DiffusionModel, names: Iterable[str]) -> torch.Tensor:
    """(D,) bool, True on the token columns of the named layout slices (``valid``,
    ``gaussian``, ``center``, ``radii``, ``rotation``, ``z``)."""
    layout = token_layout(model.config.latent_dim)
    mask = torch.zeros(model.config.token_dim, dtype=torch.bool)
    for name in names:
        mask[layout[name]] = True
    return mask


def decode_tokens(model: DiffusionModel, tokens: torch.Tensor) -> list[tuple[np.ndarray, Gaussian, bool]]:
    """Clean tokens (P, D) -> per slot ``(z float32 (Z,), Gaussian, valid)``, all rescaling reverted."""
    z, g, valid = model.scaling.from_tokens(tokens.detach().to(torch.float64).numpy())
    return parts_from_slots(z, g, valid, model.config.min_radius)


def category_rows(model: DiffusionModel, category: str | None, n: int) -> torch.Tensor | None:
    """(n,) int64 category embedding rows for ``category`` (None: "any category" -> None).

    Raises:
        InvalidValueError: a category the model does not know.
    """
    return model.category_tensor(category, n)


def shape_category(model: DiffusionModel, shape: PartShape, n: int = 1) -> torch.Tensor | None:
    """The rows of ``shape``'s ``category`` metadata when the model knows it, else None."""
    name = shape.metadata.get(CATEGORY_KEY)
    return category_rows(model, name, n) if name in model.config.categories else None
