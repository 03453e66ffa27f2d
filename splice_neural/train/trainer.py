"""The training loop: batches, optimisation, logging, validation, checkpoints, resume.

Single process or data-parallel under ``torchrun`` (DDP; gloo on CPU, nccl on CUDA).
Randomness is derived from ``(seed, rank, step)`` for every step, so a resumed run draws
exactly the batches the uninterrupted run would have drawn.

Output directory layout::

    out/
      train_config.json     the TrainConfig used
      metrics.jsonl         one JSON object per line ("kind": "train" | "val" | "end")
      checkpoint/           weights.safetensors + config.json (load_checkpoint reads it),
                            optimizer.pt and train_state.json (for --resume)
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from safetensors.torch import load_file
from torch.nn.parallel import DistributedDataParallel
from tqdm import tqdm

from splice_backends.hardware import warn_if_bf16_emulated
from splice_core.atomic import write_atomic, write_text_atomic
from splice_core.errors import InvalidValueError
from splice_neural.checkpoint_files import WEIGHTS_FILE, load_weights, state_blob
from splice_neural.model.checkpoint import read_checkpoint_config, save_checkpoint
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel
from splice_neural.torch_state import torch_run_state
from splice_neural.train.batch import (
    MomentCache,
    Sampler,
    TrainingBatch,
    build_batch,
    default_sampler,
)
from splice_neural.train.config import TrainConfig
from splice_neural.train.distributed import DistributedContext, available_cpus
from splice_neural.train.objective import LOSS_NAMES, TrainingObjective, batch_arguments
from splice_neural.train.validate import evaluate, validation_truths

CHECKPOINT_DIR = "checkpoint"
OPTIMIZER_FILE = "optimizer.pt"
#: With ``ema_decay``: the raw (not averaged) weights, for resuming.
RAW_WEIGHTS_FILE = "raw_weights.safetensors"
STATE_FILE = "train_state.json"
METRICS_FILE = "metrics.jsonl"


class WarmupCosine(Protocol):
    """The schedule fields :func:`learning_rate` reads (TrainConfig, DistillConfig)."""

    lr: float
    lr_warmup_steps: int
    lr_final_fraction: float


def learning_rate(config: WarmupCosine, step: int, progress: float) -> float:
    """Linear warm-up over ``lr_warmup_steps``, then cosine decay over ``progress`` in [0, 1]
    to ``lr_final_fraction · lr``."""
    warm = min(1.0, (step + 1) / config.lr_warmup_steps) if config.lr_warmup_steps else 1.0
    floor = config.lr_final_fraction
    cosine = floor + (1.0 - floor) * 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))
    return config.lr * warm * cosine


def load_initial_weights(model: SpliceModel, directory: str | os.PathLike[str]) -> None:
    """Load the weights of checkpoint ``directory`` into ``model`` (fine-tuning's start).

    Raises:
        InvalidValueError: the checkpoint's model config is not ``model.config``.
    """
    stored = ModelConfig.from_dict(read_checkpoint_config(directory)["model"])
    if stored != model.config:
        raise InvalidValueError(f"init checkpoint {directory}: its model config differs from the one being trained")
    load_weights(model, directory, "checkpoint")


def step_seed(seed: int, rank: int, step: int) -> list[int]:
    """Entropy for ``np.random.default_rng`` at one step of one process."""
    return [seed, rank, step]


class Trainer:
    """Trains a :class:`SpliceModel` on training records.

    Args:
        config: the training configuration.
        train_records: indexable records (e.g. ``RecordDataset(..., "train")``).
        val_records: held-out records for validation (may be empty).
        out_dir: output directory (see module docstring).
        sampler: point sampler (default ``splice_neural.data.record.sample_training_points``).
        resume: continue from ``out_dir/checkpoint`` when it holds a training state.
        context: process placement (default: read from torchrun's environment).
        sitting_minutes: stop this process after this long (then save, so ``resume``
            continues); the learning-rate schedule always spans ``config.minutes`` of
            training in total, however many sittings it takes.
        init: a checkpoint folder to start from (fine-tuning): its weights are loaded
            before training (its model config must equal ``config.model``); the
            optimizer and schedule start fresh. A resumed state takes precedence.
    """

    def __init__(
        self,
        config: TrainConfig,
        train_records: Sequence[Any],
        val_records: Sequence[Any],
        out_dir: str | os.PathLike[str],
        sampler: Sampler | None = None,
        resume: bool = False,
        context: DistributedContext | None = None,
        sitting_minutes: float | None = None,
        init: str | os.PathLike[str] | None = None,
    ) -> None:
        if len(train_records) == 0:
            raise InvalidValueError("no training records")
        if sitting_minutes is not None and not sitting_minutes > 0:
            raise InvalidValueError(f"sitting_minutes must be positive, got {sitting_minutes!r}")
        self.sitting_seconds = None if sitting_minutes is None else 60.0 * float(sitting_minutes)
        self.config = config
        self.train_records = train_records
        self.out_dir = Path(out_dir)
        self.sampler = sampler or default_sampler(config.subvoxel_targets)
        self.context = context or DistributedContext.from_environment(config.device)
        n_val = min(config.val_shapes, len(val_records)) if self.context.is_main else 0
        self.val_records = [val_records[i] for i in range(n_val)]
        self.device = self.context.device
        if config.bf16:  # asked for: honoured, but said where it is emulated
            warn_if_bf16_emulated(self.device, "training with bf16 was asked for", "set bf16 to false")
        self.threads = config.num_threads or max(1, available_cpus() // self.context.local_world_size)
        with torch_run_state(self.threads, seed=config.seed):
            self.model = SpliceModel(config.model)
        self.init = None if init is None else str(init)
        if init is not None:  # before the average and DDP copy the weights
            load_initial_weights(self.model, init)
        self.model = self.model.to(self.device)
        self.objective: torch.nn.Module = TrainingObjective(self.model, config)
        if self.context.distributed:
            device_ids = [self.device.index] if self.device.type == "cuda" else None
            self.objective = DistributedDataParallel(self.objective, device_ids=device_ids)
        self.optimizer = torch.optim.Adam(
            self.model.parameters(),
            lr=config.lr,
            betas=config.adam_betas,
            weight_decay=config.weight_decay,
            foreach=True,
        )
        # float32 running average of every floating-point tensor of the state dict
        self.ema: dict[str, torch.Tensor] | None = (
            {k: v.detach().float().clone() for k, v in self.model.state_dict().items()} if config.ema_decay else None
        )
        self.step = 0
        self.elapsed_before = 0.0
        self.last_validation: dict[str, float] = {}
        self._validated_step = -1
        self._validation_seconds = 0.0
        self._moments = MomentCache()
        self._executor = ThreadPoolExecutor(max_workers=1) if config.prefetch else None
        self._pending: tuple[int, Future] | None = None
        if resume:
            self._load_state()

    # --- state ----------------------------------------------------------------------
    @property
    def checkpoint_dir(self) -> Path:
        return self.out_dir / CHECKPOINT_DIR

    def _load_state(self) -> None:
        state_path = self.checkpoint_dir / STATE_FILE
        if not state_path.is_file():
            return
        state = json.loads(state_path.read_text(encoding="utf-8"))
        weights = load_file(str(self.checkpoint_dir / WEIGHTS_FILE), device="cpu")
        if self.ema is not None:  # the checkpoint's weights are the average; the raw ones lie beside
            self.ema = {k: v.float().to(self.device) for k, v in weights.items()}
            weights = load_file(str(self.checkpoint_dir / RAW_WEIGHTS_FILE), device="cpu")
        self.model.load_state_dict(weights, strict=True)
        optimizer_state = torch.load(self.checkpoint_dir / OPTIMIZER_FILE, map_location=self.device, weights_only=True)
        self.optimizer.load_state_dict(optimizer_state)
        self.step = int(state["step"])
        self.elapsed_before = float(state["elapsed_s"])
        self.last_validation = dict(state.get("validation", {}))
        self.init = state.get("init", self.init)  # where a resumed fine-tune started
        self._validated_step = self.step

    def save(self, elapsed: float) -> None:
        """Write weights + config, optimizer state, then the training state (main process)."""
        metadata = {"step": self.step, "elapsed_s": elapsed, "validation": self.last_validation}
        if self.init is not None:
            metadata["init"] = self.init
        with self._averaged_weights():
            save_checkpoint(self.model, self.config, self.checkpoint_dir, metadata=metadata)
        if self.ema is not None:
            blob = state_blob({k: v.float() for k, v in self.model.state_dict().items()}, "splice-raw-weights", 1)
            write_atomic(self.checkpoint_dir / RAW_WEIGHTS_FILE, lambda file: file.write(blob))
        write_atomic(
            self.checkpoint_dir / OPTIMIZER_FILE,
            lambda file: torch.save(self.optimizer.state_dict(), file),
        )
        write_text_atomic(self.checkpoint_dir / STATE_FILE, json.dumps(metadata, indent=2) + "\n")

    def _log(self, row: dict[str, Any]) -> None:
        with open(self.out_dir / METRICS_FILE, "a", encoding="utf-8") as file:
            file.write(json.dumps(row) + "\n")

    @property
    def finished(self) -> bool:
        """True when the planned time or step budget is already used (a resume would train 0 steps)."""
        return self.elapsed_before >= 60.0 * self.config.minutes or 0 < self.config.max_steps <= self.step

    # --- steps ----------------------------------------------------------------------
    def _progress(self, elapsed: float) -> float:
        progress = elapsed / (60.0 * self.config.minutes)
        if self.config.max_steps:
            progress = max(progress, self.step / self.config.max_steps)
        return progress

    def make_batch(self, step: int) -> tuple[TrainingBatch, torch.Tensor]:
        """The batch and latent noise of ``step`` for this process (a pure function of
        ``(seed, rank, step)`` and the data)."""
        cfg = self.config
        rng = np.random.default_rng(step_seed(cfg.seed, self.context.rank, step))
        n_records = len(self.train_records)
        replace = cfg.batch_shapes > n_records
        indices = rng.choice(n_records, size=cfg.batch_shapes, replace=replace)
        records = [self.train_records[int(i)] for i in indices]
        batch = build_batch(records, rng, cfg, self.sampler, self._moments)
        generator = torch.Generator().manual_seed(int(rng.integers(2**62)))
        noise = torch.randn(batch.valid.shape + (cfg.model.latent_dim,), generator=generator)
        return batch, noise

    def _batch_for(self, step: int) -> tuple[TrainingBatch, torch.Tensor]:
        """``make_batch(step)``, taken from the prefetch thread when it has it, and
        the next step's batch queued behind it."""
        if self._executor is None:
            return self.make_batch(step)
        pending = self._pending
        result = pending[1].result() if pending and pending[0] == step else self.make_batch(step)
        self._pending = (step + 1, self._executor.submit(self.make_batch, step + 1))
        return result

    def train_step(self) -> torch.Tensor:
        """One optimisation step; returns the loss components (see ``LOSS_NAMES``)."""
        cfg = self.config
        batch, noise = self._batch_for(self.step)
        batch = batch.to(self.device)
        self.objective.train()
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=cfg.bf16):
            loss, components = self.objective(**batch_arguments(batch), noise=noise.to(self.device))
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if cfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), cfg.grad_clip)
        self.optimizer.step()
        if self.ema is not None:
            self._update_average()
        self.step += 1
        return components

    @torch.no_grad()
    def _update_average(self) -> None:
        # warm-up (1 + step) / (10 + step): early averages do not remember the random start
        decay = min(self.config.ema_decay, (1.0 + self.step) / (10.0 + self.step))
        for name, value in self.model.state_dict().items():
            average = self.ema[name]
            if value.is_floating_point():
                average.mul_(decay).add_(value.detach().float(), alpha=1.0 - decay)
            else:
                average.copy_(value)

    @contextlib.contextmanager
    def _averaged_weights(self) -> Iterator[None]:
        """Within the block the model holds the averaged weights (no-op without EMA)."""
        if self.ema is None:
            yield
            return
        raw = {k: v.detach().clone() for k, v in self.model.state_dict().items()}
        self.model.load_state_dict({k: v.to(raw[k].dtype) for k, v in self.ema.items()})
        try:
            yield
        finally:
            self.model.load_state_dict(raw)

    def validate(self, resolution: int | None = None) -> dict[str, float]:
        """Evaluate on the validation records (main process only)."""
        if not self.val_records:
            return {}
        self.model.eval()
        try:
            with self._averaged_weights():
                metrics = evaluate(
                    self.model,
                    self.val_records,
                    resolution or self.config.val_resolution,
                    self.config.bf16,
                    validation_truths(self.val_records, self.config.subvoxel_targets),
                )
        finally:
            self.model.train()
        self.last_validation = metrics
        self._validated_step = self.step
        return metrics

    def close(self) -> None:
        """Stop the prefetch thread (training can still continue afterwards, unprefetched)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
            self._pending = None

    # --- loop -----------------------------------------------------------------------
    def _decide(
        self, elapsed: float, since_val: float, since_ckpt: float, since_start: float = 0.0
    ) -> tuple[bool, bool, bool]:
        """Rank 0's (stop, validate, checkpoint) for this step, shared with every rank.

        Training stops early enough for the final validation (as long as the last one
        took) to fit in the budget.
        """
        cfg = self.config
        reserve = self._validation_seconds if self.val_records else 0.0
        stop = elapsed + reserve >= 60.0 * cfg.minutes or 0 < cfg.max_steps <= self.step
        stop = stop or (self.sitting_seconds is not None and since_start + reserve >= self.sitting_seconds)
        by_time = cfg.val_every_minutes > 0 and since_val >= 60 * cfg.val_every_minutes
        by_step = cfg.val_every_steps > 0 and self.step % cfg.val_every_steps == 0
        validate = (by_time or by_step) and 0 < self.step != self._validated_step
        checkpoint = cfg.checkpoint_every_minutes > 0 and since_ckpt >= 60 * cfg.checkpoint_every_minutes
        stop, validate, checkpoint = self.context.broadcast_flags(
            [stop, validate and not stop, checkpoint and not stop]
        )
        return stop, validate, checkpoint

    def _validate_and_log(self, elapsed: float) -> dict[str, float]:
        started = time.monotonic()
        metrics = self.validate()
        self._validation_seconds = time.monotonic() - started
        if metrics:
            self._log({"kind": "val", "step": self.step, "elapsed_s": elapsed, **metrics})
        return metrics

    def run(self) -> dict[str, Any]:
        """Train until the time budget or ``max_steps`` is reached; validate and save.

        Threads, the RNG (seeded from the config and the step, so a resume continues a
        seeded stream) and denormal flushing are set for the run and restored after it.

        Returns:
            summary: steps, elapsed seconds, last validation metrics.
        """
        # Tiny Adam moments are denormal early on: slow on x86 unless flushed.
        with torch_run_state(self.threads, seed=self.config.seed + 1 + self.step, flush_denormal=True):
            return self._run()

    def _run(self) -> dict[str, Any]:
        cfg, ctx = self.config, self.context
        if self.finished:
            raise InvalidValueError(
                f"nothing to train: {self.out_dir} has used {self.elapsed_before / 60:.1f} of its planned "
                f"{cfg.minutes:g} minutes ({self.step} steps"
                + (f" of {cfg.max_steps}" if cfg.max_steps else "")
                + "); to train on, plan a longer run deliberately: --minutes TOTAL --replan"
            )
        if ctx.is_main:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            write_text_atomic(self.out_dir / "train_config.json", json.dumps(cfg.to_dict(), indent=2) + "\n")
        start = time.monotonic()
        last_val = last_ckpt = start
        meter = _Meter(self.step, start, cfg.batch_shapes * (cfg.n_uniform + cfg.n_surface) * ctx.world_size)
        bar = tqdm(
            total=cfg.max_steps or None,
            initial=self.step,
            disable=not (ctx.is_main and cfg.progress),
            dynamic_ncols=True,
        )
        try:
            while True:
                now = time.monotonic()
                elapsed = self.elapsed_before + now - start
                stop, validate, checkpoint = self._decide(elapsed, now - last_val, now - last_ckpt, now - start)
                if stop:
                    break
                if validate:
                    if ctx.is_main:
                        metrics = self._validate_and_log(elapsed)
                        bar.set_postfix(iou=f"{metrics.get('iou', float('nan')):.3f}")
                    ctx.barrier()
                    last_val = time.monotonic()
                if checkpoint:
                    if ctx.is_main:
                        self.save(elapsed)
                    ctx.barrier()
                    last_ckpt = time.monotonic()
                for group in self.optimizer.param_groups:
                    group["lr"] = learning_rate(cfg, self.step, self._progress(elapsed))
                meter.add(self.train_step().cpu())
                bar.update(1)
                if self.step % cfg.log_every_steps == 0 or self.step == 1:  # a first line at once
                    row = meter.row(self.step, ctx, self.elapsed_before - start, self.optimizer.param_groups[0]["lr"])
                    if ctx.is_main:
                        self._log(row)
                        bar.set_postfix(loss=f"{row['total']:.3f}", acc=f"{row['accuracy']:.3f}")
        finally:
            bar.close()
            self.close()

        elapsed = self.elapsed_before + time.monotonic() - start
        if ctx.is_main:
            self._validate_and_log(elapsed)
            self.save(elapsed)
            self._log({"kind": "end", "step": self.step, "elapsed_s": elapsed})
        ctx.barrier()
        return {"steps": self.step, "elapsed_s": elapsed, "validation": self.last_validation}


class _Meter:
    """Running sums of the loss components between two log lines."""

    def __init__(self, step: int, now: float, points_per_step: int) -> None:
        self.sums = torch.zeros(len(LOSS_NAMES))
        self.step, self.time, self.points_per_step = step, now, points_per_step

    def add(self, components: torch.Tensor) -> None:
        self.sums += components

    def row(self, step: int, context: DistributedContext, clock_offset: float, lr: float) -> dict[str, Any]:
        """A ``"train"`` metrics row (means over processes and steps), then reset.

        ``clock_offset + time.monotonic()`` is the run's elapsed time.
        """
        steps = max(1, step - self.step)
        means = context.mean(self.sums.to(context.device)).cpu() / steps
        now = time.monotonic()
        seconds = max(now - self.time, 1e-9)
        row: dict[str, Any] = {
            "kind": "train",
            "step": step,
            "elapsed_s": clock_offset + now,
            "lr": lr,
            "steps_per_s": steps / seconds,
            "points_per_s": steps * self.points_per_step / seconds,
        }
        row.update({name: float(v) for name, v in zip(LOSS_NAMES, means.tolist(), strict=True)})
        self.sums.zero_()
        self.step, self.time = step, now
        return row
