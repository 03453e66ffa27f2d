"""Generation with the part-set diffusion model; every result is an ordinary ``PartShape``.

* :func:`generate_shapes` — random whole shapes; the number of parts is whatever the
  validity flags say at the end. With a ``check`` (e.g.
  :class:`~splice_neural.diffusion.well_formed.WellFormedCheck`) the shapes it refuses
  are drawn again, up to ``tries`` draws each.
* :func:`complete_shapes` — part completion: the given parts are held (RePaint
  replacement of their tokens at every step) and the other slots are inpainted.
* :func:`generate_with_structure` — structure-preserving generation: every pose ``g`` and
  validity flag is held, new codes ``z`` are generated.
* :func:`vary_parts` — the same for chosen parts only: their codes are regenerated,
  every pose and every other part's code is held (the ``vary`` op).

All functions are pure given ``seed``; ``n`` results are sampled as one batch.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import attrs
import torch

from splice_core.errors import InvalidValueError
from splice_core.part import Part
from splice_core.shape import PartShape
from splice_neural.diffusion.conditioning import (
    category_rows,
    column_mask,
    decode_tokens,
    generator_for,
    shape_category,
    slot_tensor,
)
from splice_neural.diffusion.model import DiffusionModel
from splice_neural.diffusion.rescale import token_layout
from splice_neural.diffusion.sampler import Known, ddim_sample
from splice_neural.diffusion.tokens import pack_slots, shape_slots
from splice_neural.diffusion_defaults import COMPLETION_GUIDANCE, COMPLETION_RESAMPLE, GENERATION_GUIDANCE

#: Metadata key recording how a shape was made.
GENERATOR_KEY = "generator"


def _check_n(n: int) -> int:
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise InvalidValueError(f"n must be a positive integer, got {n!r}")
    return int(n)


def _check_dim(model: DiffusionModel, shape: PartShape) -> None:
    if shape.dim_z is not None and shape.dim_z != model.config.latent_dim:
        raise InvalidValueError(
            f"the shape's latent size {shape.dim_z} does not match the diffusion model's {model.config.latent_dim}"
        )


def _sample(
    model: DiffusionModel,
    n: int,
    seed: int,
    steps: int,
    eta: float,
    known: Known | None,
    resample: int = 1,
    category: torch.Tensor | None = None,
    guidance: float = 1.0,
) -> torch.Tensor:
    """Denoise ``n`` sets from pure noise at ``t = T`` -> clean tokens (n, P, D)."""
    generator = generator_for(seed)
    config = model.config
    x_T = torch.randn((n, config.max_parts, config.token_dim), generator=generator, dtype=torch.float32)
    return ddim_sample(
        model,
        x_T,
        model.schedule.steps,
        steps,
        generator,
        eta=eta,
        known=known,
        resample=resample,
        category=category,
        guidance=guidance,
    )


def _check_guidance(guidance: float) -> None:
    if not guidance > 0:  # also refuses NaN
        raise InvalidValueError(f"guidance must be a positive number, got {guidance!r}")


def _new_parts(slots: list, start: int = 0) -> list[Part]:
    return [Part(z=z, g=g) for z, g, valid in slots[start:] if valid]


#: The ``check`` metadata of a checked random shape: the check passed it, or refused every draw.
CHECK_PASSED, CHECK_FAILED = "passed", "failed"
#: Seeds of the later draws of :func:`generate_shapes` (``seed + draw * RETRY_SEED_STRIDE``).
RETRY_SEED_STRIDE = 1_000_003


def _check_tries(tries: int, check: Callable[[PartShape], bool] | None) -> int:
    if isinstance(tries, bool) or int(tries) != tries or tries < 1:
        raise InvalidValueError(f"tries must be a positive integer, got {tries!r}")
    if tries > 1 and check is None:
        raise InvalidValueError("tries > 1 needs a check that says which shapes to draw again")
    return int(tries)


def generate_shapes(
    model: DiffusionModel,
    n: int = 1,
    seed: int = 0,
    steps: int = 100,
    eta: float = 1.0,
    category: str | None = None,
    guidance: float = GENERATION_GUIDANCE,
    check: Callable[[PartShape], bool] | None = None,
    tries: int = 1,
) -> list[PartShape]:
    """Sample ``n`` random shapes.

    Args:
        model: the diffusion model.
        n: number of shapes.
        seed: seeds all randomness.
        steps: DDIM steps from ``T`` (the paper uses all 1000 DDPM steps).
        eta: DDIM stochasticity (1 by default: on a briefly trained model it gave far fewer
            broken parts than deterministic DDIM, see the diffusion issue note).
        category: generate shapes of this category (a category-conditioned model only);
            None samples any category.
        guidance: classifier-free guidance scale for ``category`` (1: none; ignored
            without a category), see :data:`~splice_neural.diffusion_defaults.GENERATION_GUIDANCE`.
        check: ``check(shape) -> bool``, False for a shape to draw again (e.g.
            :class:`~splice_neural.diffusion.well_formed.WellFormedCheck`); None keeps
            every first draw.
        tries: draws per shape at most, the first included (> 1 needs ``check``). The
            refused shapes are drawn again together, draw ``k`` seeded
            ``seed + k * RETRY_SEED_STRIDE``; a shape refused every time keeps its first draw.
    Returns:
        ``n`` shapes with unlabelled parts. A set whose flags all come out invalid keeps
        its most confident slot, so every shape has at least one part. With a ``check``
        each shape's metadata records ``draws`` (how many it took) and ``check``
        (:data:`CHECK_PASSED` or :data:`CHECK_FAILED`).
    """
    n = _check_n(n)
    tries = _check_tries(tries, check)
    rows = category_rows(model, category, n)
    _check_guidance(guidance)
    metadata = {GENERATOR_KEY: "random", "seed": seed} | ({"category": category} if category else {})

    def draw(indices: list[int], draw_seed: int) -> list[PartShape]:
        picked = None if rows is None else rows[indices]
        x = _sample(model, len(indices), draw_seed, steps, eta, known=None, category=picked, guidance=float(guidance))
        return [_random_shape(model, x[row], {**metadata, "index": index}) for row, index in enumerate(indices)]

    shapes = draw(list(range(n)), seed)
    if check is None:
        return shapes
    passed = [bool(check(shape)) for shape in shapes]
    draws = [1] * n
    for attempt in range(1, tries):
        again = [index for index in range(n) if not passed[index]]
        if not again:
            break
        for index, shape in zip(again, draw(again, seed + attempt * RETRY_SEED_STRIDE), strict=True):
            draws[index] += 1
            if check(shape):
                shapes[index], passed[index] = shape, True
    return [
        shape.with_metadata(draws=str(draws[i]), check=CHECK_PASSED if passed[i] else CHECK_FAILED)
        for i, shape in enumerate(shapes)
    ]


def _random_shape(model: DiffusionModel, tokens: torch.Tensor, metadata: dict) -> PartShape:
    """One sampled set (P, D) -> a shape of its valid slots (the most confident one if none is)."""
    slots = decode_tokens(model, tokens)
    parts = _new_parts(slots)
    if not parts:
        flag = token_layout(model.config.latent_dim)["valid"]
        z, g, _ = slots[int(tokens[:, flag].argmax())]
        parts = [Part(z=z, g=g)]
    return PartShape(parts=parts, metadata=metadata)


def complete_shapes(
    model: DiffusionModel,
    shape: PartShape,
    keep: Sequence[int] | None = None,
    n: int = 1,
    seed: int = 0,
    steps: int = 100,
    eta: float = 1.0,
    resample: int = COMPLETION_RESAMPLE,
    guidance: float = COMPLETION_GUIDANCE,
) -> list[PartShape]:
    """Hold some parts of ``shape`` and inpaint the rest of the set.

    Args:
        model: the diffusion model.
        shape: the shape to complete.
        keep: indices of valid parts to hold (default: all valid parts).
        n: number of completions.
        seed: seeds all randomness.
        steps: DDIM steps from ``T``.
        eta: DDIM stochasticity (stochastic sampling harmonises inpainting better).
        resample: RePaint resampling jumps per step (1 = none; default
            :data:`COMPLETION_RESAMPLE`).
        guidance: classifier-free guidance towards the shape's ``category`` (1: none;
            ignored for a shape without one; default :data:`COMPLETION_GUIDANCE`).
    Returns:
        ``n`` shapes: the held parts first (the same ``Part`` objects, so labels and
        values are untouched), then the generated parts (unlabelled).
    """
    n = _check_n(n)
    _check_dim(model, shape)
    keep = shape.valid_indices if keep is None else tuple(sorted(set(keep)))
    bad = sorted(set(keep) - set(shape.valid_indices))
    if bad:
        raise InvalidValueError(f"complete: parts {bad} are not valid parts of the shape")
    held = [shape.parts[i] for i in keep]
    config = model.config
    z, g, valid = pack_slots(held, config.max_parts, config.latent_dim)
    values = slot_tensor(model, z, g, valid)[None].expand(n, -1, -1)
    mask = torch.zeros(n, config.max_parts, config.token_dim, dtype=torch.bool)
    mask[:, : len(held)] = True
    results = []
    _check_guidance(guidance)
    category = shape_category(model, shape, n)
    x = _sample(model, n, seed, steps, eta, Known(values, mask), resample, category, float(guidance))
    for index in range(n):
        slots = decode_tokens(model, x[index])
        metadata = {**shape.metadata, GENERATOR_KEY: "completion", "seed": seed, "index": index}
        results.append(PartShape(parts=held + _new_parts(slots, start=len(held)), metadata=metadata))
    return results


def generate_with_structure(
    model: DiffusionModel, shape: PartShape, n: int = 1, seed: int = 0, steps: int = 100, eta: float = 1.0
) -> list[PartShape]:
    """New shape codes ``z`` for a fixed structure: every pose and validity flag is held.

    Args:
        model: the diffusion model.
        shape: gives the structure (its valid parts' poses).
        n, seed, steps, eta: as in :func:`generate_shapes`.
    Returns:
        ``n`` shapes with the same parts (indices, poses, labels, deleted parts) and new ``z``.
    """
    n = _check_n(n)
    _check_dim(model, shape)
    config = model.config
    indices = shape.valid_indices
    if not indices:
        raise InvalidValueError("generate_with_structure: the shape has no valid parts")
    z, g, valid = shape_slots(shape, config.max_parts, config.latent_dim)
    values = slot_tensor(model, z, g, valid)[None].expand(n, -1, -1)
    mask = column_mask(model, ["valid", "gaussian"]).expand(n, config.max_parts, -1).clone()
    mask[:, len(indices) :] = True
    results = []
    x = _sample(model, n, seed, steps, eta, Known(values, mask), category=shape_category(model, shape, n))
    for index in range(n):
        slots = decode_tokens(model, x[index])
        replacements = {i: attrs.evolve(shape.parts[i], z=slots[slot][0]) for slot, i in enumerate(indices)}
        metadata = {**shape.metadata, GENERATOR_KEY: "structure", "seed": seed, "index": index}
        results.append(shape.replace_parts(replacements).with_metadata(**metadata))
    return results


def vary_parts(
    model: DiffusionModel, shape: PartShape, parts: Sequence[int], seed: int = 0, steps: int = 50, eta: float = 1.0
) -> PartShape:
    """New codes ``z`` for ``parts`` (valid part indices); every pose and every other code is held.

    Returns:
        the shape with only those parts' ``z`` replaced (labels, poses, indices kept).
    """
    _check_dim(model, shape)
    config = model.config
    indices = shape.valid_indices
    chosen = set(int(i) for i in parts)
    if not chosen or not chosen <= set(indices):
        raise InvalidValueError(f"vary_parts: parts {sorted(chosen)} must be valid parts of the shape ({indices})")
    z, g, valid = shape_slots(shape, config.max_parts, config.latent_dim)
    values = slot_tensor(model, z, g, valid)[None]
    mask = column_mask(model, ["valid", "gaussian"]).expand(1, config.max_parts, -1).clone()
    mask[:, len(indices) :] = True
    z_columns = token_layout(config.latent_dim)["z"]
    for slot, index in enumerate(indices):
        if index not in chosen:
            mask[0, slot, z_columns] = True
    known = Known(values, mask)
    slots = decode_tokens(model, _sample(model, 1, seed, steps, eta, known, category=shape_category(model, shape))[0])
    replacements = {i: attrs.evolve(shape.parts[i], z=slots[slot][0]) for slot, i in enumerate(indices) if i in chosen}
    return shape.replace_parts(replacements)
