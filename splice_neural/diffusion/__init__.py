"""Latent diffusion over part sets (paper: "User Editing and Diffusion-based Refinement").

A shape is a set of up to ``max_parts`` tokens ``validity | packed g (15) | z``, rescaled
as the paper's supplementary describes (:mod:`.rescale`). A permutation-equivariant
transformer (:mod:`.denoiser`) predicts the noise of a standard 1000-step linear DDPM
(:mod:`.schedule`); a DDIM sampler with RePaint-style replacement (:mod:`.sampler`) serves
refinement (:mod:`.refine`), random generation, part completion and structure-preserving
generation (:mod:`.generate`). :func:`train_diffusion` trains it on an encoded training set.

Training code (:mod:`.train`, :mod:`.train_state`, :mod:`.encode`) is imported only
when ``train_diffusion``, ``TrainResult`` or ``encode_training_set`` is first used.
"""

from splice_core.lazy_exports import lazy_exports
from splice_neural.diffusion.checkpoint import DEFAULT_DIFFUSION_DIR, load_diffusion, save_diffusion
from splice_neural.diffusion.config import DiffusionConfig, DiffusionTrainConfig
from splice_neural.diffusion.generate import complete_shapes, generate_shapes, generate_with_structure
from splice_neural.diffusion.model import DiffusionModel
from splice_neural.diffusion.refine import refine_shape
from splice_neural.diffusion.rescale import TokenScaling, random_shape_scale, token_layout
from splice_neural.diffusion.sampler import Known, ddim_sample, noise_tokens
from splice_neural.diffusion.schedule import NoiseSchedule
from splice_neural.diffusion.shape_set import load_shape_set, save_shape_set
from splice_neural.diffusion.well_formed import WellFormedCheck, well_formed_check

__all__ = [
    "DEFAULT_DIFFUSION_DIR",
    "DiffusionConfig",
    "DiffusionModel",
    "DiffusionTrainConfig",
    "Known",
    "NoiseSchedule",
    "TokenScaling",
    "TrainResult",
    "WellFormedCheck",
    "complete_shapes",
    "ddim_sample",
    "encode_training_set",
    "generate_shapes",
    "generate_with_structure",
    "load_diffusion",
    "load_shape_set",
    "noise_tokens",
    "random_shape_scale",
    "refine_shape",
    "save_diffusion",
    "save_shape_set",
    "token_layout",
    "train_diffusion",
    "well_formed_check",
]

_LAZY = {
    "TrainResult": "splice_neural.diffusion.train",
    "train_diffusion": "splice_neural.diffusion.train",
    "encode_training_set": "splice_neural.diffusion.encode",
}
__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)
