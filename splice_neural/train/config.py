"""The one training configuration: model architecture, losses, augmentation, schedule.

Saved as JSON beside every checkpoint (``config.json`` holds ``{"model": ..., "train":
...}``). Load a partial JSON over the defaults with :meth:`TrainConfig.from_dict`.
"""

from __future__ import annotations

import math
from typing import Any

import attrs
from attrs import validators as v

from splice_core.known_fields import from_known_fields
from splice_neural.model.config import ModelConfig

_probability = [v.ge(0.0), v.le(1.0)]


@attrs.frozen(kw_only=True)
class AugmentConfig:
    """Edit-aware augmentation (paper §3.2; docs/architecture.md, "Edit-aware targets").

    Every training sample draws a whole-shape similarity transform (with probability
    ``global_prob``) and, independently, per-part edits of a random subset of parts
    (with probability ``part_edit_prob``). The occupancy target is recomputed exactly
    from per-part occupancy, ``occ(x) = OR_i occ_i(T_i⁻¹ x)``, and the same ``T_i`` is
    applied to each part's predicted Gaussian.

    The paper's ranges (translation U[-0.5, 0.5], scale exp(U[-0.5, 0.5]), rotation
    ±π/4 with 10 % probability) are for its own normalisation; our shapes fill
    [-0.5, 0.5]³ and the decoding box is [-0.55, 0.55]³, so translations and scales
    are narrower by default and translations are clipped so the moved centroid stays
    within ``keep_inside``.
    """

    global_prob: float = attrs.field(default=0.5, validator=_probability)
    """Probability that a sample gets a whole-shape transform (the rest stay canonical,
    which is what reconstruction is measured on)."""
    global_translate: float = attrs.field(default=0.08, validator=v.ge(0.0))
    """Whole-shape translation, uniform in [-a, a] per axis (shape units)."""
    global_log_scale: float = attrs.field(default=0.15, validator=v.ge(0.0))
    """Whole-shape scale exp(U[-b, b]) about the origin."""
    global_rotate_prob: float = attrs.field(default=0.1, validator=_probability)
    """Probability of a whole-shape rotation (paper: 10 %, few so principal axes stay
    unambiguous)."""
    rotate_max_angle: float = attrs.field(default=math.pi / 6, validator=v.ge(0.0))
    """Largest rotation angle about a uniformly random axis (paper π/4, authors' code
    π/6)."""
    part_edit_prob: float = attrs.field(default=0.6, validator=_probability)
    """Probability that a sample gets per-part edits (the anti-"ghost" augmentation)."""
    part_select_prob: float = attrs.field(default=0.3, validator=_probability)
    """In an edited sample, each part is edited with this probability (at least one)."""
    part_translate: float = attrs.field(default=0.25, validator=v.ge(0.0))
    """Per-part translation, uniform in [-a, a] per axis."""
    part_log_scale: float = attrs.field(default=0.3, validator=v.ge(0.0))
    """Per-part scale exp(U[-b, b]) about the part's centroid."""
    part_rotate_prob: float = attrs.field(default=0.15, validator=_probability)
    """Probability that an edited part is also rotated (about its centroid)."""
    part_drop_prob: float = attrs.field(default=0.1, validator=_probability)
    """Probability that a sample deletes one random part (shapes with >= 3 parts); the
    target then omits it, teaching the decoder that deleted means gone."""
    part_copy_prob: float = attrs.field(default=0.05, validator=_probability)
    """Probability that a sample duplicates one random part (the copy is then moved by
    a per-part edit)."""
    keep_inside: float = attrs.field(default=0.42, validator=v.gt(0.0))
    """Translations are clipped so every transformed part centroid stays in
    [-keep_inside, keep_inside]³."""
    ellipsoid_target_prob: float = attrs.field(default=0.0, validator=_probability)
    """Authors' trick: with this probability a sample's target is the union of its
    (transformed, detached) predicted ellipsoids at the endpoint radius, tying each
    Gaussian to its geometry. Off by default: it trades reconstruction IoU for it."""


@attrs.frozen(kw_only=True)
class TrainConfig:
    """Everything one training run needs besides the data and output directories."""

    model: ModelConfig = attrs.field(factory=ModelConfig)
    """Network architecture (stored with the checkpoint)."""
    augment: AugmentConfig = attrs.field(factory=AugmentConfig)
    """Edit-aware augmentation."""
    seed: int = 0
    """Seeds weight initialisation and all sampling (per step and per process, so a
    resumed run draws the same batches it would have drawn)."""

    # --- batches ----------------------------------------------------------------
    batch_shapes: int = attrs.field(default=8, validator=v.ge(1))
    """Shapes per optimisation step per process (global batch = this x processes)."""
    n_uniform: int = attrs.field(default=1024, validator=v.ge(0))
    """Query points per shape drawn uniformly in the occupancy box."""
    n_surface: int = attrs.field(default=2048, validator=v.ge(0))
    """Query points per shape drawn near the surface (Gaussian noise ``surface_sigma``)."""
    surface_sigma: float = attrs.field(default=0.02, validator=v.gt(0.0))
    subvoxel_targets: bool = False
    """Label training points by the records' signed distance grids (a surface between
    cell centres) instead of the nearest occupancy cell (a 64³ staircase); needs a cache
    prepared with ``--distance-grids``."""
    """Standard deviation of the near-surface noise (paper: 0.02)."""
    max_parts: int = attrs.field(default=0, validator=v.ge(0))
    """Cap on parts per shape (random subset, target recomputed); 0 = no cap."""

    # --- losses -----------------------------------------------------------------
    occupancy_weight: float = attrs.field(default=10.0, validator=v.ge(0.0))
    """Weight of the occupancy BCE (authors' code: 10)."""
    occupancy_pos_weight: float = attrs.field(default=1.0, validator=v.gt(0.0))
    """Weight of occupied points in the BCE (authors: 0.75; 1.0 is unbiased for IoU)."""
    nll_weight: float = attrs.field(default=1.0, validator=v.ge(0.0))
    """λ_nll, Gaussian NLL of the part's voxels (paper: 1)."""
    kl_weight: float = attrs.field(default=1e-5, validator=v.ge(0.0))
    """λ_KL (paper: 1e-5; authors' code: 1e-3)."""
    attention_guidance: bool = True
    """Ablation switch: False turns the attention-guiding loss off."""
    attention_weight: float = attrs.field(default=0.1, validator=v.ge(0.0))
    """λ_attn (paper: 0.1)."""
    sample_latent: bool = True
    """Sample ``z = μ + σ·ε`` in training (VAE); False uses ``μ``."""

    # --- optimisation -------------------------------------------------------------
    lr: float = attrs.field(default=5e-4, validator=v.gt(0.0))
    """Adam peak learning rate. The paper uses 1e-4 for a day on 8 GPUs; with a
    90-minute CPU budget (a few thousand steps) 5e-4 with warm-up and cosine decay
    converges several times faster and is stable with this pre-LN decoder."""
    lr_warmup_steps: int = attrs.field(default=100, validator=v.ge(0))
    """Linear warm-up steps."""
    lr_final_fraction: float = attrs.field(default=0.05, validator=_probability)
    """Cosine decay ends at this fraction of ``lr`` when the budget runs out."""
    adam_betas: tuple[float, float] = attrs.field(default=(0.9, 0.999), converter=tuple)
    """Adam betas."""
    weight_decay: float = attrs.field(default=0.0, validator=v.ge(0.0))
    """Adam weight decay (L2)."""
    ema_decay: float = attrs.field(default=0.0, validator=[v.ge(0.0), v.lt(1.0)])
    """Exponential moving average of the weights (e.g. 0.999; 0 = off). When on, validation
    and the checkpoint's ``weights.safetensors`` use the average; the raw weights are
    kept beside them for ``--resume``."""
    grad_clip: float = attrs.field(default=1.0, validator=v.ge(0.0))
    """Global gradient-norm clip; 0 = off."""
    minutes: float = attrs.field(default=90.0, validator=v.gt(0.0))
    """Wall-clock budget (validation included); the LR schedule follows the elapsed
    fraction of it, or of ``max_steps`` if that is reached first."""
    max_steps: int = attrs.field(default=0, validator=v.ge(0))
    """Stop after this many steps; 0 = only the time budget."""

    # --- runtime ------------------------------------------------------------------
    device: str = "auto"
    """``"auto"`` (CUDA when available), ``"cpu"`` or ``"cuda"``/``"cuda:N"``."""
    bf16: bool = False
    """bf16 autocast for convolutions and linear layers (CPU or CUDA). Gaussian and
    pose maths, attention softmax and losses stay float32."""
    num_threads: int = attrs.field(default=0, validator=v.ge(0))
    """Torch intra-op threads per process; 0 = available cores / local processes."""
    prefetch: bool = False
    """Build the next batch (augmentation + point sampling, NumPy) in a background
    thread while the current step runs. Off by default: on a 2-core CPU with 2 torch
    threads, the extra thread's NumPy/BLAS work makes torch's OpenMP threads spin and a
    step became ~5x slower; it pays off only with spare cores (e.g. next to a GPU)."""
    progress: bool = True
    """tqdm progress bar (main process only)."""
    log_every_steps: int = attrs.field(default=20, validator=v.ge(1))
    """Write a metrics line to ``metrics.jsonl`` every this many steps."""
    val_every_minutes: float = attrs.field(default=20.0, validator=v.ge(0.0))
    """Validate every this many minutes (0 = only at the end)."""
    val_every_steps: int = attrs.field(default=0, validator=v.ge(0))
    """Also validate every this many steps (0 = off)."""
    val_shapes: int = attrs.field(default=6, validator=v.ge(0))
    """Held-out shapes used by validation (the first ones of the test split)."""
    val_resolution: int = attrs.field(default=64, validator=v.ge(4))
    """Grid resolution of the validation IoU and ghost fraction."""
    checkpoint_every_minutes: float = attrs.field(default=10.0, validator=v.ge(0.0))
    """Save a resumable checkpoint every this many minutes (and always at the end)."""

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary (nested ``model`` and ``augment``)."""
        data = attrs.asdict(self)
        data["adam_betas"] = list(self.adam_betas)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Build from a (possibly partial) dictionary; missing fields keep defaults,
        unknown fields are an error naming them."""
        data = dict(data)
        for key, nested in (("model", ModelConfig), ("augment", AugmentConfig)):
            if key in data:
                data[key] = from_known_fields(nested, {**attrs.asdict(nested()), **data[key]})
        return from_known_fields(cls, data)

    def merged(self, overrides: dict[str, Any]) -> TrainConfig:
        """A copy with ``overrides`` (nested dictionaries allowed) applied."""
        data = self.to_dict()
        for key, value in overrides.items():
            if key in ("model", "augment") and isinstance(value, dict):
                data[key] = {**data[key], **value}
            else:
                data[key] = value
        return TrainConfig.from_dict(data)
