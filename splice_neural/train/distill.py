"""Distil the decoder of a trained checkpoint into a smaller, faster one.

The student is a whole :class:`SpliceModel` whose part encoder and pose mixer are the
teacher's, frozen and bit-identical, so it reads the same ``z`` and ``g`` (a saved
shape decodes with either checkpoint) and only its decoder is new: fewer, narrower
cross-attention blocks (:data:`DECODER_FIELDS` may differ, nothing else may).

Each step draws the teacher's own training batch (the same edit-aware augmentation,
:func:`~splice_neural.train.batch.build_batch`), embeds the edited parts once, and
trains the student's decoder on three terms:

* ``distill``: cross-entropy of the student's logits against the teacher's occupancy
  probability ``σ(logit_t)`` at every query point (so it learns the teacher's surface,
  ghosts and all, which is what an edit of a saved shape should look like);
* ``truth``: cross-entropy against the exact target (weight ``truth_weight``), so
  where the teacher is wrong the student is not pushed all the way there;
* ``attention``: ``KL(α_t ‖ α_s)`` of the per-point attention over parts (weight
  ``attention_weight``), which colouring, part picking and the incremental re-mesher's
  stale region read.

Output folder: ``checkpoint/`` (a normal checkpoint folder, plus ``optimizer.pt`` and
``distill_state.json`` for ``resume``), ``metrics.jsonl``. Randomness is a pure
function of ``(seed, step)``, like the trainer's.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np
import torch
import torch.nn.functional as F
from attrs import validators as v
from safetensors.torch import load_file

from splice_core.atomic import write_atomic, write_text_atomic
from splice_core.errors import InvalidValueError
from splice_core.known_fields import from_known_fields
from splice_neural.checkpoint_files import WEIGHTS_FILE, state_blob
from splice_neural.model.checkpoint import save_checkpoint
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel
from splice_neural.model.pose import transform_gaussians
from splice_neural.torch_state import torch_run_state
from splice_neural.train.batch import MomentCache, Sampler, TrainingBatch, build_batch, default_sampler
from splice_neural.train.config import TrainConfig
from splice_neural.train.trainer import (
    CHECKPOINT_DIR,
    METRICS_FILE,
    OPTIMIZER_FILE,
    RAW_WEIGHTS_FILE,
    learning_rate,
)

#: Model fields a student may change: the decoder's. Everything the encoder and the
#: mixer read must stay the teacher's, or the copied weights would not fit.
DECODER_FIELDS = frozenset(
    {
        "width",
        "heads",
        "cross_attention_layers",
        "ffn_multiplier",
        "occupancy_mlp_layers",
        "point_frequencies",
        "attention_local_features",
        "local_frequencies",
        "attention_readout",
        "attention_window",
    }
)
#: The output folder is laid out like the trainer's, with its own state file.
STATE_FILE = "distill_state.json"
LOSS_NAMES = ("total", "distill", "truth", "attention", "sign_agreement")


@attrs.frozen(kw_only=True)
class DistillConfig:
    """How to distil. ``student`` holds the decoder fields that differ from the teacher."""

    student: dict[str, Any] = attrs.field(
        factory=lambda: {"width": 64, "heads": 4, "cross_attention_layers": 2, "occupancy_mlp_layers": 3}
    )
    minutes: float = attrs.field(default=60.0, validator=v.gt(0))
    """Planned length; the learning rate decays (cosine) over it."""
    lr: float = attrs.field(default=1.0e-3, validator=v.gt(0))
    lr_warmup_steps: int = attrs.field(default=100, validator=v.ge(0))
    lr_final_fraction: float = attrs.field(default=0.05, validator=[v.ge(0), v.le(1)])
    batch_shapes: int = attrs.field(default=8, validator=v.ge(1))
    n_uniform: int = attrs.field(default=1024, validator=v.ge(0))
    n_surface: int = attrs.field(default=2048, validator=v.ge(0))
    truth_weight: float = attrs.field(default=0.25, validator=v.ge(0))
    attention_weight: float = attrs.field(default=0.1, validator=v.ge(0))
    augment: dict[str, Any] = attrs.field(factory=dict)
    """Changes to the teacher's edit augmentation (:class:`~splice_neural.train.config.AugmentConfig`
    fields). The teacher labels whatever the batch holds, so the student can be shown
    edits the teacher never trained on, e.g. part rotations beyond its ±30°."""
    init: str | None = None
    """A checkpoint (folder or bundled name) whose decoder weights the student starts
    from instead of random ones, e.g. the bundled ``fast`` to fine-tune it with a changed
    decoder field that adds parameters (``attention_window``); those keep their initial
    values, every other decoder weight must match in name and shape."""
    steps_per_batch: int = attrs.field(default=2, validator=v.ge(1))
    """Student steps on each teacher batch: the teacher's decode costs about four
    student steps, so reusing its targets once buys more updates per minute."""
    ema_decay: float = attrs.field(default=0.999, validator=[v.ge(0), v.lt(1)])
    grad_clip: float = attrs.field(default=1.0, validator=v.gt(0))
    seed: int = 0
    num_threads: int = attrs.field(default=0, validator=v.ge(0))
    """0: all the cores torch sees."""
    checkpoint_every_minutes: float = attrs.field(default=10.0, validator=v.gt(0))
    log_every_steps: int = attrs.field(default=20, validator=v.ge(1))

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DistillConfig:
        return from_known_fields(cls, data)


def student_config(teacher: ModelConfig, changes: dict[str, Any]) -> ModelConfig:
    """The teacher's config with decoder fields ``changes`` applied.

    Raises:
        InvalidValueError: a change names a field outside :data:`DECODER_FIELDS`.
    """
    outside = sorted(set(changes) - DECODER_FIELDS)
    if outside:
        raise InvalidValueError(
            f"student: {', '.join(outside)} cannot differ from the teacher (only decoder fields: "
            f"{', '.join(sorted(DECODER_FIELDS))})"
        )
    return attrs.evolve(teacher, **changes)


def make_student(teacher: SpliceModel, changes: dict[str, Any], seed: int) -> SpliceModel:
    """A student whose encoder and mixer are copies of the teacher's (frozen)."""
    with torch_run_state(0, seed=seed):
        student = SpliceModel(student_config(teacher.config, changes))
    student.encoder.load_state_dict(teacher.encoder.state_dict())
    student.mixer.load_state_dict(teacher.mixer.state_dict())
    for parameter in list(student.encoder.parameters()) + list(student.mixer.parameters()):
        parameter.requires_grad_(False)
    return student


def attention_divergence(teacher: torch.Tensor, student: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean ``KL(α_t ‖ α_s)`` over points.

    Args:
        teacher, student: (B, N, P) attention rows (sum to 1 over valid parts; a windowed
            student's sum to at most 1, the rest going to its "nothing here" key, and are
            compared renormalised over the parts).
        valid: (B, P) bool.
    """
    eps = 1e-6
    mask = valid.unsqueeze(1).float()
    t = teacher.float() * mask
    s = student.float() * mask
    s = s / s.sum(-1, keepdim=True).clamp_min(eps)
    kl = (t * (torch.log(t + eps) - torch.log(s + eps))).sum(-1)
    return kl.mean()


@attrs.frozen(eq=False)
class TeacherTargets:
    """What the teacher makes of one batch (all without gradients).

    Attributes:
        h: (B, P, H) embeddings of the edited parts (the student's input too).
        logits: (B, N) teacher occupancy logits; attention: (B, N, P).
    """

    batch: TrainingBatch
    h: torch.Tensor
    logits: torch.Tensor
    attention: torch.Tensor


@torch.no_grad()
def teacher_targets(teacher: SpliceModel, batch: TrainingBatch) -> TeacherTargets:
    """Encode (mean codes), apply the batch's edits, embed and decode with the teacher."""
    encoding = teacher.encode_distribution(batch.part_voxels, batch.centroids, batch.valid)
    edited = transform_gaussians(encoding.gaussian.float(), batch.part_transforms.float())
    h = teacher.embed(encoding.mean, edited, batch.valid)
    logits, attention = teacher.decode(h, batch.valid, batch.points)
    return TeacherTargets(batch=batch, h=h, logits=logits, attention=attention)


def load_decoder_init(student: SpliceModel, checkpoint: str) -> list[str]:
    """Copy the decoder weights of ``checkpoint`` into ``student``; returns the names of
    the student's decoder weights it does not hold (left as initialised).

    Raises:
        InvalidValueError: ``checkpoint`` holds a decoder weight the student lacks, or one
            of another shape.
    """
    from splice_neural.bundled import resolve_checkpoint

    weights = load_file(str(resolve_checkpoint(checkpoint) / WEIGHTS_FILE), device="cpu")
    decoder = {name.removeprefix("decoder."): t for name, t in weights.items() if name.startswith("decoder.")}
    own = student.decoder.state_dict()
    extra = sorted(set(decoder) - set(own))
    wrong = sorted(name for name in set(decoder) & set(own) if decoder[name].shape != own[name].shape)
    if extra or wrong:
        raise InvalidValueError(
            f"init: {checkpoint} does not fit the student's decoder "
            f"(weights it lacks: {', '.join(extra) or 'none'}; of another shape: {', '.join(wrong) or 'none'})"
        )
    missing = student.decoder.load_state_dict(decoder, strict=False).missing_keys
    return sorted(missing)


def distillation_losses(
    student: SpliceModel, targets: TeacherTargets, config: DistillConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """The student's losses on one batch the teacher has decoded.

    Returns:
        total loss (scalar, differentiable in the student's decoder), components
        (len(LOSS_NAMES),) detached float32.
    """
    batch = targets.batch
    weight = batch.point_weight
    logits, attention = student.decode(targets.h, batch.valid, batch.points)
    norm = weight.sum().clamp_min(1.0)

    def cross_entropy(target: torch.Tensor) -> torch.Tensor:
        per_point = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
        return (per_point * weight).sum() / norm

    distill = cross_entropy(torch.sigmoid(targets.logits))
    truth = cross_entropy(batch.occupancy)
    attn = attention_divergence(targets.attention, attention, batch.valid)
    total = distill + config.truth_weight * truth + config.attention_weight * attn
    agree = (((logits > 0) == (targets.logits > 0)).float() * weight).sum() / norm
    return total, torch.stack([total, distill, truth, attn, agree]).detach().float()


class Distiller:
    """Trains a student decoder against ``teacher`` on ``records`` (see module docstring).

    Args:
        teacher: the trained network (kept frozen, in eval mode).
        teacher_train: the teacher's training config (augmentation, sampling targets).
        config: the distillation settings.
        records: training records (never the test split).
        out_dir: output folder.
        resume: continue from ``out_dir/checkpoint`` when it holds a state.
        sitting_minutes: stop (and save) after this long in this process.
        teacher_name: recorded in the checkpoint's metadata.
        sampler: point sampler (default: the teacher's training targets).
    """

    def __init__(
        self,
        teacher: SpliceModel,
        teacher_train: TrainConfig,
        config: DistillConfig,
        records: Sequence[Any],
        out_dir: str | os.PathLike[str],
        resume: bool = False,
        sitting_minutes: float | None = None,
        teacher_name: str = "",
        sampler: Sampler | None = None,
    ) -> None:
        if len(records) == 0:
            raise InvalidValueError("no training records")
        self.teacher = teacher.eval()
        for parameter in self.teacher.parameters():
            parameter.requires_grad_(False)
        self.config = config
        try:
            self.batch_config = teacher_train.merged(
                {
                    "batch_shapes": config.batch_shapes,
                    "n_uniform": config.n_uniform,
                    "n_surface": config.n_surface,
                    "augment": config.augment,
                }
            )
        except (TypeError, ValueError) as error:
            raise InvalidValueError(f"distill augment: {error}") from error
        self.records = records
        self.out_dir = Path(out_dir)
        self.sitting_seconds = None if sitting_minutes is None else 60.0 * sitting_minutes
        self.teacher_name = teacher_name
        self.sampler = sampler or default_sampler(teacher_train.subvoxel_targets)
        self.threads = config.num_threads or torch.get_num_threads()
        self.student = make_student(teacher, config.student, config.seed)
        self.init_missing = load_decoder_init(self.student, config.init) if config.init else []
        self.parameters = [p for p in self.student.decoder.parameters() if p.requires_grad]
        self.optimizer = torch.optim.Adam(self.parameters, lr=config.lr, foreach=True)
        self.ema = {k: t.detach().clone() for k, t in self.student.state_dict().items()}
        self.step = 0
        self.elapsed_before = 0.0
        self._moments = MomentCache()
        self._targets: tuple[int, TeacherTargets] | None = None
        if resume:
            self._load_state()

    @property
    def checkpoint_dir(self) -> Path:
        return self.out_dir / CHECKPOINT_DIR

    def make_batch(self, index: int) -> TrainingBatch:
        """Batch number ``index`` (a pure function of ``(seed, index)`` and the records)."""
        rng = np.random.default_rng([self.config.seed, index])
        count = len(self.records)
        indices = rng.choice(count, size=self.config.batch_shapes, replace=self.config.batch_shapes > count)
        chosen = [self.records[int(i)] for i in indices]
        return build_batch(chosen, rng, self.batch_config, self.sampler, self._moments)

    def train_step(self, progress: float) -> torch.Tensor:
        """One optimisation step; returns the loss components."""
        lr = learning_rate(self.config, self.step, progress)
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        self.student.train()
        batch_index = self.step // self.config.steps_per_batch
        if self._targets is None or self._targets[0] != batch_index:
            self._targets = (batch_index, teacher_targets(self.teacher, self.make_batch(batch_index)))
        total, components = distillation_losses(self.student, self._targets[1], self.config)
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        torch.nn.utils.clip_grad_norm_(self.parameters, self.config.grad_clip)
        self.optimizer.step()
        with torch.no_grad():
            decay = min(self.config.ema_decay, (1 + self.step) / (10 + self.step))
            # Only the decoder trains; the copied encoder and mixer stay as they are.
            for name, value in self.student.decoder.state_dict().items():
                if value.dtype.is_floating_point:
                    self.ema[f"decoder.{name}"].lerp_(value, 1.0 - decay)
        self.step += 1
        return components

    def averaged_student(self) -> SpliceModel:
        """A copy of the student with the running-average weights (what is saved)."""
        model = SpliceModel(self.student.config)
        model.load_state_dict(self.ema)
        return model.eval()

    def save(self, elapsed: float) -> None:
        """Checkpoint (averaged weights), raw weights, optimizer, then the state file."""
        metadata = {
            "step": self.step,
            "elapsed_s": elapsed,
            "distilled_from": self.teacher_name,
            "distill": self.config.to_dict(),
        }
        save_checkpoint(self.averaged_student(), self.student.config, self.checkpoint_dir, metadata=metadata)
        raw = state_blob(self.student.state_dict(), "splice-raw-weights", 1)
        write_atomic(self.checkpoint_dir / RAW_WEIGHTS_FILE, lambda file: file.write(raw))
        write_atomic(self.checkpoint_dir / OPTIMIZER_FILE, lambda file: torch.save(self.optimizer.state_dict(), file))
        state = {"step": self.step, "elapsed_s": elapsed, "config": self.config.to_dict()}
        write_text_atomic(self.checkpoint_dir / STATE_FILE, json.dumps(state, indent=2))

    def _load_state(self) -> None:
        state_path = self.checkpoint_dir / STATE_FILE
        if not state_path.is_file():
            return
        state = json.loads(state_path.read_text(encoding="utf-8"))
        if DistillConfig.from_dict(state["config"]).student != self.config.student:
            raise InvalidValueError(f"resume: {self.checkpoint_dir} holds a student of another shape")
        self.ema = load_file(str(self.checkpoint_dir / WEIGHTS_FILE), device="cpu")
        self.student.load_state_dict(load_file(str(self.checkpoint_dir / RAW_WEIGHTS_FILE), device="cpu"))
        self.optimizer.load_state_dict(
            torch.load(self.checkpoint_dir / OPTIMIZER_FILE, map_location="cpu", weights_only=True)
        )
        self.step = int(state["step"])
        self.elapsed_before = float(state["elapsed_s"])

    def run(self, max_steps: int | None = None) -> dict[str, Any]:
        """Train until the planned minutes (or ``max_steps`` more steps, or the sitting)
        are spent; save at every checkpoint interval and at the end."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        planned = 60.0 * self.config.minutes
        start = time.perf_counter()
        last_save = start
        running = torch.zeros(len(LOSS_NAMES))
        counted = 0
        first_step = self.step
        with torch_run_state(self.threads, seed=None), (self.out_dir / METRICS_FILE).open("a") as log:
            while True:
                now = time.perf_counter()
                elapsed = self.elapsed_before + now - start
                sitting_over = self.sitting_seconds is not None and now - start >= self.sitting_seconds
                steps_over = max_steps is not None and self.step - first_step >= max_steps
                if elapsed >= planned or sitting_over or steps_over:
                    break
                running += self.train_step(elapsed / planned)
                counted += 1
                if self.step % self.config.log_every_steps == 0:
                    row = {"kind": "train", "step": self.step, "elapsed_s": round(elapsed, 1)}
                    row |= {name: round(float(x) / counted, 5) for name, x in zip(LOSS_NAMES, running, strict=True)}
                    log.write(json.dumps(row) + "\n")
                    log.flush()
                    running.zero_()
                    counted = 0
                if now - last_save >= 60.0 * self.config.checkpoint_every_minutes:
                    self.save(self.elapsed_before + time.perf_counter() - start)
                    last_save = time.perf_counter()
            elapsed = self.elapsed_before + time.perf_counter() - start
            self.save(elapsed)
        return {"step": self.step, "elapsed_s": round(elapsed, 1), "checkpoint": str(self.checkpoint_dir)}
