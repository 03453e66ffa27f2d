"""Diffusion refinement of an edited shape (paper: 100 noising + 100 denoising steps).

The shape's valid parts are noised to step ``t`` and denoised back. Which parts exist
never changes: every slot's validity flag is held (a deleted part stays deleted, the
padding stays empty). Optionally the part centres (``keep_positions``), every part's
whole pose (``keep_poses``: only the codes are refined) or whole chosen parts
(``keep_parts``) are held too, by RePaint replacement at every step; held values
are copied from the input afterwards, so they come back bit-identical. Part labels and
sources survive.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import attrs

from splice_core.errors import InvalidValueError
from splice_core.gaussian import Gaussian
from splice_core.shape import PartShape
from splice_neural.diffusion.conditioning import (
    column_mask,
    decode_tokens,
    generator_for,
    shape_category,
    slot_tensor,
)
from splice_neural.diffusion.model import DiffusionModel
from splice_neural.diffusion.sampler import Known, ddim_sample, noise_tokens
from splice_neural.diffusion.tokens import shape_slots

#: The pose components of a part token, and every component ``hold`` may name.
POSE_COMPONENTS = ("center", "radii", "rotation")
COMPONENTS = (*POSE_COMPONENTS, "z")


def refine_shape(
    model: DiffusionModel,
    shape: PartShape,
    t: int = 100,
    steps: int | None = None,
    keep_positions: bool = False,
    keep_parts: Sequence[int] = (),
    seed: int = 0,
    eta: float = 1.0,
    keep_poses: bool = False,
    hold: Collection[str] = (),
    keep_plausible: bool = False,
) -> PartShape:
    """Noise ``shape`` to step ``t`` and denoise it.

    Args:
        model: the diffusion model.
        shape: the shape to refine (its latent size must match the model's).
        t: noise level 0..T (0 returns ``shape`` itself).
        steps: denoising steps (default ``t``: every step, as in the paper).
        keep_positions: hold every part's Gaussian centre.
        keep_parts: indices (into ``shape.parts``) of valid parts to hold entirely.
        seed: seeds all randomness; the same inputs and seed give the same result.
        eta: DDIM stochasticity (1 with ``steps == t`` is DDPM ancestral sampling).
        keep_poses: hold every part's Gaussian (centre, radii, rotation) and refine only
            the codes. The shipped model denoises part centres no better than the noise
            it is given (``benchmarks/diffusion_components.py``), so a full refine at
            t=100 moves parts apart; with the poses held an unedited shape keeps its
            shape (IoU 0.95 to the input against 0.25).
        hold: components of every valid part to hold, any of :data:`COMPONENTS`
            (``keep_positions`` is ``hold=("center",)``, ``keep_poses`` the three pose
            components); what ``benchmarks/diffusion_components.py`` varies.
        keep_plausible: also hold whole every part the model finds plausible
            (:func:`~splice_neural.diffusion.plausibility.plausible_parts`, probed with
            ``seed``): only the parts it would draw otherwise are refined.
    Returns:
        a new shape with the same parts (same indices, labels, validity).
    Raises:
        InvalidValueError: bad ``t``/``steps``, a latent size mismatch, too many parts, a
            kept index that is not a valid part, or an unknown ``hold`` component.
    """
    config = model.config
    try:
        t = model.schedule.check_step(t, "refine t")
    except ValueError as error:
        raise InvalidValueError(str(error)) from None
    if steps is not None and steps < 1:
        raise InvalidValueError(f"refine steps must be >= 1, got {steps}")
    if shape.dim_z is not None and shape.dim_z != config.latent_dim:
        raise InvalidValueError(
            f"refine: the shape's latent size {shape.dim_z} does not match the diffusion model's {config.latent_dim}"
        )
    held = set(hold) | ({"center"} if keep_positions else set()) | (set(POSE_COMPONENTS) if keep_poses else set())
    if not held <= set(COMPONENTS):
        raise InvalidValueError(f"refine: hold {sorted(held - set(COMPONENTS))}: expected some of {list(COMPONENTS)}")
    indices = shape.valid_indices
    kept = set(keep_parts)
    if not kept <= set(indices):
        raise InvalidValueError(f"refine: keep_parts {sorted(kept - set(indices))} are not valid parts of the shape")
    if t == 0 or not indices:
        return shape
    if keep_plausible:
        from splice_neural.diffusion.plausibility import plausible_parts

        kept |= set(plausible_parts(model, shape, seed=seed))
        if kept >= set(indices):
            return shape

    z, g, valid = shape_slots(shape, config.max_parts, config.latent_dim)
    x0 = slot_tensor(model, z, g, valid)[None]
    slots = len(indices)
    mask = column_mask(model, ["valid"]).expand(config.max_parts, -1).clone()
    mask[slots:] = True  # padding stays canonical
    if held:
        mask[:slots] |= column_mask(model, sorted(held))
    for slot, index in enumerate(indices):
        if index in kept:
            mask[slot] = True
    known = Known(values=x0, mask=mask[None])

    generator = generator_for(seed)
    x_t = noise_tokens(model, x0, t, generator)
    category = shape_category(model, shape)
    x = ddim_sample(model, x_t, t, steps or t, generator, eta=eta, known=known, category=category)
    decoded = decode_tokens(model, x[0])

    replacements = {}
    for slot, index in enumerate(indices):
        if index in kept:
            continue
        part = shape.parts[index]
        new_z, new_g, _ = decoded[slot]
        if "z" in held:
            new_z = part.z
        if held >= set(POSE_COMPONENTS):
            new_g = part.g
        elif held & set(POSE_COMPONENTS):
            new_g = Gaussian(**{name: getattr(part.g if name in held else new_g, name) for name in POSE_COMPONENTS})
        replacements[index] = attrs.evolve(part, z=new_z, g=new_g)
    return shape.replace_parts(replacements)
