"""What the diffusion evaluation runs on: its settings, the real shapes, and the seeded
diffusion calls that the measurements and the picture share.

The picture redraws shapes the measurements made; both go through the functions here
with the same arguments, so the results are bit-identical and a shared memoised decoder
(:class:`~splice_apps.evaluation.decoded_shapes.ShapeDecoder`) decodes each once.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from splice_core.shape import PartShape
from splice_neural.diffusion import DiffusionModel, complete_shapes, generate_shapes, refine_shape
from splice_neural.diffusion_defaults import (
    COMPLETION_GUIDANCE,
    COMPLETION_RESAMPLE,
    GENERATION_GUIDANCE,
    GENERATION_TRIES,
)

#: ``check(shape) -> bool``: False for a generated shape to draw again.
Check = Callable[[PartShape], bool]

#: Label words of the parts a completion keeps, and of the part legs must lie below.
KEEP_WORDS = ("seat", "back")
SEAT_WORD = "seat"


@attrs.frozen(kw_only=True)
class DiffusionEvalConfig:
    """What one diffusion evaluation covers.

    Attributes:
        n_generate: generated shapes per group (per category for a conditioned model).
        resolution: meshing grid of every decode (cells per axis).
        seed: seeds every measurement.
        steps: DDIM steps of generation and completion.
        n_points: surface samples per cloud for the set metrics.
        refine_ts: noise levels of the unedited-shape refine (the first is pictured).
        n_refine: real test shapes refined (None: all that fit the model).
        n_extreme: real test shapes given the extreme edit.
        completion_tries: completions per chair.
        completion_resample: RePaint resampling per completion step (the library's default).
        generation_guidance: classifier-free guidance of generated shapes (the library's default).
        completion_guidance: the same for completions.
        generation_tries: draws per generated shape at most, when the evaluation is given
            a well-formedness check (``splice generate``'s default).
        frame_size: pixel size of one frame of the picture.
    """

    n_generate: int = attrs.field(default=16, validator=attrs.validators.ge(1))
    resolution: int = attrs.field(default=64, validator=attrs.validators.ge(4))
    seed: int = 0
    steps: int = attrs.field(default=100, validator=attrs.validators.ge(1))
    n_points: int = attrs.field(default=2048, validator=attrs.validators.ge(1))
    refine_ts: tuple[int, ...] = attrs.field(default=(100, 10), converter=tuple)
    n_refine: int | None = None
    n_extreme: int = 8
    completion_tries: int = attrs.field(default=4, validator=attrs.validators.ge(1))
    completion_resample: int = attrs.field(default=COMPLETION_RESAMPLE, validator=attrs.validators.ge(1))
    generation_guidance: float = attrs.field(default=GENERATION_GUIDANCE, validator=attrs.validators.gt(0))
    generation_tries: int = attrs.field(default=GENERATION_TRIES, validator=attrs.validators.ge(1))
    completion_guidance: float = attrs.field(default=COMPLETION_GUIDANCE, validator=attrs.validators.gt(0))
    frame_size: int = 160


#: The defaults (an immutable value, shared as the functions' default argument).
DEFAULT_CONFIG = DiffusionEvalConfig()


@attrs.frozen(eq=False)
class RealShape:
    """A real (non-procedural) shape of a prepared dataset, reduced to what the
    evaluation needs (records keep large per-part grids).

    Attributes:
        category, source: from the record.
        surface_points: (M, 3) float32 ground-truth surface samples.
        shape: the record encoded by the autoencoder (when an encoder was given, else None).
    """

    category: str
    source: str
    surface_points: np.ndarray
    shape: PartShape | None = None


def load_real_shapes(data: str | Path, split: str, encoder: Any | None = None) -> list[RealShape]:
    """The real records of one split of a prepared dataset, encoded when ``encoder``
    (a ``SpliceModel``) is given. Real means a non-procedural manifest entry, so the
    procedural records (most of a cache) are never loaded."""
    from splice_neural.data.record_dataset import RecordDataset
    from splice_neural.data.sources import is_procedural
    from splice_neural.encoding import encode_record

    dataset = RecordDataset(data, split=split)
    shapes = []
    for index, entry in enumerate(dataset.entries):
        if is_procedural(entry["source"]):
            continue
        record = dataset[index]
        shape = encode_record(encoder, record) if encoder is not None else None
        shapes.append(RealShape(record.category, str(record.source), record.surface_points, shape))
    return shapes


def fits(model: DiffusionModel, shape: PartShape | None) -> bool:
    """Whether the model can take ``shape``: at least one and at most ``max_parts`` valid parts."""
    return shape is not None and 0 < shape.n_valid <= model.config.max_parts


# --- the seeded calls --------------------------------------------------------------------


def generation_groups(model: DiffusionModel, categories: Iterable[str]) -> list[str | None]:
    """The categories to generate: those of ``categories`` the model is conditioned on, or
    ``[None]`` (one unconditional group) for an unconditional model or when none overlap."""
    known = model.config.categories
    shared = [c for c in sorted(set(categories)) if c in known]
    return shared if shared else [None]


def generate_group(
    model: DiffusionModel, config: DiffusionEvalConfig, category: str | None, check: Check | None = None
) -> list[PartShape]:
    """``config.n_generate`` shapes of ``category`` (None: any), seed ``config.seed``; with
    a ``check`` (``splice generate``'s well-formedness check) each refused shape is drawn
    again, up to ``config.generation_tries`` draws, else every first draw is kept."""
    tries = config.generation_tries if check is not None else 1
    return generate_shapes(
        model,
        config.n_generate,
        config.seed,
        steps=config.steps,
        category=category,
        guidance=config.generation_guidance,
        check=check,
        tries=tries,
    )


#: What ``refine`` holds by default (``keep=plausible``): every part's centre, and every
#: part the model finds plausible whole (:data:`DEFAULT_REFINE_PLAUSIBLE`).
DEFAULT_REFINE_HOLD = ("center",)
DEFAULT_REFINE_PLAUSIBLE = True


def refine_at(
    model: DiffusionModel,
    shape: PartShape,
    t: int,
    seed: int,
    hold: tuple[str, ...] = (),
    keep_plausible: bool = False,
) -> PartShape:
    """``shape`` refined at noise level ``t`` (t denoising steps, the paper's setting),
    holding the token components ``hold`` of every part (``("center",)`` is
    ``keep=positions``, with ``keep_plausible`` refine's default ``keep=plausible``;
    nothing held is ``keep=none``)."""
    return refine_shape(model, shape, t=t, seed=seed, hold=hold, keep_plausible=keep_plausible)


def label_words(label: str | None) -> set[str]:
    """The lower-case words of a part label (``seat_single_surface`` -> seat, single, surface)."""
    return set(re.split(r"[^a-z0-9]+", (label or "").lower())) - {""}


def completion_keep(shape: PartShape, words: Sequence[str] = KEEP_WORDS) -> tuple[int, ...] | None:
    """Valid parts whose label contains one of ``words`` as a word (``seat_support``,
    ``back_frame_vertical_bar``, ``chair_back``), or None when some word has no part or
    nothing would be left to complete."""
    keep = [i for i in shape.valid_indices if label_words(shape.parts[i].label) & set(words)]
    found = set().union(*(label_words(shape.parts[i].label) for i in keep)) if keep else set()
    if not set(words) <= found or len(keep) == shape.n_valid:
        return None
    return tuple(keep)


def completion_chairs(model: DiffusionModel, shapes: Sequence[PartShape]) -> list[tuple[PartShape, tuple[int, ...]]]:
    """``(chair, kept part indices)`` for the shapes with ``category`` metadata ``chair``
    whose labels name a seat and a back part, that the model can take, and that have
    parts to add and room in the set for them."""
    chairs = []
    for shape in shapes:
        keep = completion_keep(shape) if shape.metadata.get("category") == "chair" else None
        if keep is not None and fits(model, shape) and len(keep) < model.config.max_parts:
            chairs.append((shape, keep))
    return chairs


def complete_chair(
    model: DiffusionModel, shape: PartShape, keep: tuple[int, ...], config: DiffusionEvalConfig, index: int
) -> list[PartShape]:
    """``config.completion_tries`` completions of chair number ``index`` (seed ``config.seed + index``)."""
    seed = config.seed + index
    return complete_shapes(
        model,
        shape,
        keep=keep,
        n=config.completion_tries,
        seed=seed,
        steps=config.steps,
        resample=config.completion_resample,
        guidance=config.completion_guidance,
    )
