"""Hyper-parameters of the part-set diffusion model: one frozen, documented, JSON config.

:class:`DiffusionConfig` fixes the architecture, the noise schedule and the token
rescaling (everything a checkpoint needs to be rebuilt); :class:`DiffusionTrainConfig`
holds the optimisation settings, which only training reads. The defaults are scaled for
a 2-core CPU (4 layers, width 256, 8 heads; the paper uses 8 layers, width 512, 16 heads),
and the token rescaling departs from the paper's where the December A/B showed it
failing on this data (validity flag ±1, log radii, ``z`` ×0.5, v-prediction).
"""

from __future__ import annotations

import math
from typing import Any

import attrs
from attrs import validators as v

from splice_core.errors import InvalidValueError
from splice_core.known_fields import from_known_fields

#: Denoiser output parameterisations (see :attr:`DiffusionConfig.prediction`).
PREDICTIONS = ("epsilon", "x0", "v", "preconditioned")
#: Values of fields added after the first checkpoints were written (those files lack them).
LEGACY_FIELDS = {"prediction": "epsilon", "radii_encoding": "linear"}
#: Token column groups that :attr:`DiffusionConfig.token_rms` gives a scale for.
TOKEN_GROUPS = ("valid", "center", "radii", "rotation", "z")


def _positive(instance: Any, attribute: attrs.Attribute, value: float) -> None:
    if not value > 0:
        raise InvalidValueError(f"{attribute.name} must be > 0, got {value}")


def _optional_positive(instance: Any, attribute: attrs.Attribute, value: float | None) -> None:
    if value is not None:
        _positive(instance, attribute, value)


def _scale_range(instance: Any, attribute: attrs.Attribute, value: tuple[float, float]) -> None:
    low, high = value
    if not 0 < low <= high:
        raise InvalidValueError(f"{attribute.name} must satisfy 0 < low <= high, got {value}")


def _real_share(instance: Any, attribute: attrs.Attribute, value: Any) -> None:
    shares = value.values() if isinstance(value, dict) else [] if value is None else [value]
    if not all(isinstance(share, int | float) and 0.0 <= share <= 1.0 for share in shares):
        raise ValueError(f"{attribute.name} must be a share in [0, 1] or a category -> share mapping, got {value!r}")


def _pair(value: Any) -> tuple[float, float]:
    low, high = value
    return float(low), float(high)


@attrs.frozen(kw_only=True)
class DiffusionConfig:
    """Architecture, schedule and token rescaling of :class:`~splice_neural.diffusion.DiffusionModel`.

    Serialise with :meth:`to_dict` / :meth:`from_dict` (plain JSON types only).
    """

    # --- the part set ----------------------------------------------------------------
    latent_dim: int = attrs.field(default=128, validator=v.ge(1))
    """Size of each part's shape code ``z`` (must match the autoencoder's ``latent_dim``)."""
    max_parts: int = attrs.field(default=24, validator=v.ge(1))
    """Tokens per set; shapes are padded with invalid tokens up to this many."""

    # --- denoiser --------------------------------------------------------------------
    width: int = attrs.field(default=256, validator=v.ge(1))
    """Transformer width (each token is projected to this size by an MLP)."""
    layers: int = attrs.field(default=4, validator=v.ge(1))
    """Self-attention blocks across the part tokens (no positional encoding)."""
    heads: int = attrs.field(default=8, validator=v.ge(1))
    """Attention heads; must divide ``width``."""
    ffn_multiplier: int = attrs.field(default=4, validator=v.ge(1))
    """Hidden width of each block's feed-forward layer, as a multiple of ``width``."""
    time_frequencies: int = attrs.field(default=64, validator=v.ge(1))
    """Sinusoidal frequencies of the timestep embedding (its size is twice this)."""
    dropout: float = attrs.field(default=0.0, validator=[v.ge(0.0), v.lt(1.0)])
    """Dropout in attention and feed-forward layers during training."""

    categories: tuple[str, ...] = attrs.field(default=(), converter=tuple)
    """Shape categories the denoiser can be conditioned on (e.g. ``chair``); empty for an
    unconditional model. A learned embedding per category (plus one for "any") is added
    to the timestep embedding."""
    # --- DDPM schedule ---------------------------------------------------------------
    train_steps: int = attrs.field(default=1000, validator=v.ge(1))
    """Number of diffusion steps ``T`` of the forward process."""
    beta_start: float = attrs.field(default=1e-4, validator=_positive)
    """``beta_1`` of the linear schedule."""
    beta_end: float = attrs.field(default=0.02, validator=_positive)
    """``beta_T`` of the linear schedule."""

    prediction: str = attrs.field(default="v", validator=v.in_(PREDICTIONS))
    """What the denoiser outputs: ``epsilon`` (the added noise, the paper's choice), ``x0``
    (the clean tokens), ``v`` (``sqrt(ab) noise - sqrt(1 - ab) x0``, Salimans & Ho) or
    ``preconditioned`` (Karras et al.'s preconditioning written for this VP schedule: the
    network sees unit-variance inputs and predicts a unit-variance correction to the
    linear estimate of ``x0``, so at small ``t`` the clean tokens pass through almost
    untouched; needs :attr:`token_rms`)."""
    token_rms: dict[str, float] | None = attrs.field(default=None)
    """Root mean square of the training tokens per column group (``valid``, ``center``,
    ``radii``, ``rotation``, ``z``; padding included), the data scale the
    ``preconditioned`` parameterisation uses. None until training measures it."""
    # --- token rescaling (paper, supplementary "Diffusion model") ------------------
    validity_scale: float = attrs.field(default=1.0, validator=_positive)
    """A valid part's flag is ``+validity_scale``, an invalid one's ``-validity_scale``.
    The paper uses 0.01 (validity decided in the last steps); with ~6 parts among 24
    slots the flag then hides under the noise and the denoiser cannot tell parts from
    padding, so the default is 1 (see the diffusion issue's closing note)."""
    position_scale: float = attrs.field(default=5.0, validator=_positive)
    """Multiplier of the Gaussian centres."""
    radii_scale: float = attrs.field(default=1.0, validator=_positive)
    """Multiplier of the radius column (of the radius itself, or of its standardised log)."""
    radii_encoding: str = attrs.field(default="log", validator=v.in_(("linear", "log")))
    """``linear``: the radius column is ``radius × radii_scale`` (the paper). ``log``: it is
    the standardised log radius ``(log r - log_radius_mean) / log_radius_std × radii_scale``,
    so that thin parts (radii of a few thousandths) are not drowned by the noise first."""
    log_radius_mean: float | None = attrs.field(default=None)
    """Mean log radius of the training parts (``log`` encoding; measured at training)."""
    log_radius_std: float | None = attrs.field(default=None, validator=_optional_positive)
    """Standard deviation of the training parts' log radii (``log`` encoding)."""
    rotation_scale: float = attrs.field(default=1.0, validator=_positive)
    """Multiplier of the rotation matrix entries (the paper keeps them unchanged)."""
    z_scale: float = attrs.field(default=0.5, validator=_positive)
    """Multiplier of the normalised shape code ``z / z_std``. Below 1 so that poses are
    settled before codes; the paper's 0.1 drowns ``z`` by ``t = 10`` already, so that
    refinement re-draws every part's geometry (the default is 0.5)."""
    z_std: float | None = attrs.field(default=None, validator=_optional_positive)
    """Global standard deviation of the training codes; ``z`` is divided by it before
    ``z_scale``. None until training measures it (treated as 1.0 before that)."""
    min_radius: float = attrs.field(default=1e-3, validator=_positive)
    """Denoised radii are clamped to at least this (shape units) before building a Gaussian."""

    def __attrs_post_init__(self) -> None:
        if self.width % self.heads:
            raise InvalidValueError(f"heads ({self.heads}) must divide width ({self.width})")
        if not self.beta_start < self.beta_end < 1:
            raise InvalidValueError(f"need beta_start < beta_end < 1, got {self.beta_start}, {self.beta_end}")
        if self.token_rms is not None and (
            set(self.token_rms) != set(TOKEN_GROUPS) or not all(float(x) > 0 for x in self.token_rms.values())
        ):
            raise InvalidValueError(f"token_rms needs positive values for {TOKEN_GROUPS}, got {self.token_rms}")
        if len(set(self.categories)) != len(self.categories) or not all(
            isinstance(name, str) and name for name in self.categories
        ):
            raise InvalidValueError(f"categories must be distinct non-empty names, got {list(self.categories)}")

    def category_index(self, category: str | None) -> int:
        """Embedding row of ``category``: its position in :attr:`categories`, or
        ``len(categories)`` ("any") for None.

        Raises:
            InvalidValueError: an unknown category, or any category for an unconditional model.
        """
        if category is None:
            return len(self.categories)
        if category not in self.categories:
            known = ", ".join(self.categories) or "none: the model is unconditional"
            raise InvalidValueError(f"unknown category {category!r} (the diffusion model knows: {known})")
        return self.categories.index(category)

    @property
    def token_dim(self) -> int:
        """Width of one token: validity flag (1) + packed Gaussian (15) + ``z``."""
        from splice_core.geometry import PACKED_SIZE

        return 1 + PACKED_SIZE + self.latent_dim

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary of all fields."""
        data = attrs.asdict(self)
        data["categories"] = list(self.categories)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DiffusionConfig:
        """Inverse of :meth:`to_dict`; unknown keys are an error (names them).

        Checkpoints written before a field existed get the value that was built in then
        (:data:`LEGACY_FIELDS`), not today's default.
        """
        return from_known_fields(cls, {**LEGACY_FIELDS, **data})


@attrs.frozen(kw_only=True)
class DiffusionTrainConfig:
    """Optimisation settings of :func:`~splice_neural.diffusion.train_diffusion`."""

    batch_size: int = attrs.field(default=64, validator=v.ge(1))
    """Shapes per optimisation step."""
    learning_rate: float = attrs.field(default=2e-4, validator=_positive)
    """Peak AdamW learning rate."""
    weight_decay: float = attrs.field(default=0.0, validator=v.ge(0.0))
    """AdamW weight decay."""
    warmup_steps: int = attrs.field(default=200, validator=v.ge(0))
    """Linear learning-rate warm-up from 0."""
    grad_clip: float = attrs.field(default=1.0, validator=_positive)
    """Gradient-norm clipping threshold."""
    ema_decay: float = attrs.field(default=0.999, validator=[v.ge(0.0), v.lt(1.0)])
    """Decay of the exponential moving average of the weights (the EMA weights are the
    ones saved for inference); 0 disables averaging."""
    scale_range: tuple[float, float] = attrs.field(default=(0.8, 1.2), converter=_pair, validator=_scale_range)
    """Each training shape is scaled about the origin by a factor drawn uniformly from
    this range (centres and radii; the paper's robustness augmentation)."""
    padding_weight: float = attrs.field(default=1.0, validator=v.ge(0.0))
    """Weight of a padding token's loss relative to a part token's."""
    pose_weight: float = attrs.field(default=1.0, validator=_positive)
    """Weight of each Gaussian column's error (centre, radii, rotation) relative to a
    ``z`` or validity column's. With 1 the 15 pose columns are ~10% of a token's loss
    beside its 128 ``z`` columns, although refine's fidelity hangs on the centres."""
    category_dropout: float = attrs.field(default=0.15, validator=[v.ge(0.0), v.le(1.0)])
    """With a category-conditioned model: share of training sets shown as "any category",
    so that unconditional generation keeps working."""
    lr_decay_steps: int | None = attrs.field(default=None, validator=v.optional(v.ge(1)))
    """Cosine decay of the learning rate over this many steps after the warm-up, down to
    ``lr_floor`` of the peak, where it then stays; None keeps it constant (a fixed rate
    leaves the loss on a noise floor, which is what a fine-tune decays away)."""
    lr_floor: float = attrs.field(default=0.05, validator=[v.ge(0.0), v.le(1.0)])
    """Share of the peak learning rate the cosine decay ends at."""
    low_t_share: float = attrs.field(default=0.0, validator=[v.ge(0.0), v.le(1.0)])
    """Share of each batch whose noise level is drawn from ``1..low_t_max`` instead of
    ``1..T``. Refine lives at t <= 100, a tenth of a uniform draw, and its fidelity hangs
    on how precisely the model denoises there."""
    low_t_max: int = attrs.field(default=200, validator=v.ge(1))
    """Largest noise level of the ``low_t_share`` draws."""
    real_share: float | dict[str, float] | None = attrs.field(default=None, validator=_real_share)
    """Within each category that has both real and procedural training shapes, the share
    of draws that are real; each category keeps its share of the whole set. A mapping
    names the categories it applies to (``{"airplane": 1.0}``: airplanes drawn from the
    real ones only, every other category as without it). None draws every shape alike,
    so a category's generations follow whichever source outnumbers the other there (180
    procedural against 16 real airplanes in the bundled data)."""
    log_every: int = attrs.field(default=25, validator=v.ge(1))
    """Steps between JSONL log lines."""
    checkpoint_every: int = attrs.field(default=500, validator=v.ge(1))
    """Steps between checkpoints (one is always written at the end)."""
    threads: int | None = attrs.field(default=None)
    """``torch.set_num_threads`` for the training run (None leaves it alone)."""

    def learning_rate_at(self, step: int) -> float:
        """The learning rate of optimisation step ``step`` (0-based): linear warm-up, then
        constant or (``lr_decay_steps``) cosine decay to ``lr_floor`` of the peak."""
        peak = self.learning_rate
        warm = min(1.0, (step + 1) / max(self.warmup_steps, 1))
        if self.lr_decay_steps is None or step < self.warmup_steps:
            return peak * warm
        progress = min(1.0, (step - self.warmup_steps) / self.lr_decay_steps)
        return peak * (self.lr_floor + (1.0 - self.lr_floor) * 0.5 * (1.0 + math.cos(math.pi * progress)))

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary of all fields."""
        data = attrs.asdict(self)
        data["scale_range"] = list(self.scale_range)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DiffusionTrainConfig:
        """Inverse of :meth:`to_dict`; unknown keys are an error (names them)."""
        return from_known_fields(cls, data)
