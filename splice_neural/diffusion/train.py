"""Training the part-set denoiser (epsilon prediction, uniform t in 1..T, MSE).

``train_diffusion`` takes the encoded training set (a list of ``PartShape``), writes an
inference checkpoint (EMA weights, see :mod:`splice_neural.diffusion.checkpoint`), a
resumable training state (:mod:`splice_neural.diffusion.train_state`) and a JSONL log
``train_log.jsonl`` into one directory, and resumes from that directory when it already
holds a training state.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import attrs
import numpy as np
import torch
from tqdm import tqdm

from splice_core.errors import InvalidValueError
from splice_core.shape import PartShape
from splice_neural.data.sources import is_procedural
from splice_neural.diffusion.checkpoint import load_diffusion, read_diffusion_config, save_diffusion
from splice_neural.diffusion.conditioning import CATEGORY_KEY, generator_for
from splice_neural.diffusion.config import DiffusionConfig, DiffusionTrainConfig
from splice_neural.diffusion.model import DiffusionModel
from splice_neural.diffusion.rescale import TokenScaling, token_layout
from splice_neural.diffusion.schedule import training_target
from splice_neural.diffusion.tokens import shape_slots
from splice_neural.diffusion.train_state import TrainState, has_train_state, load_train_state, save_train_state
from splice_neural.torch_state import torch_run_state

LOG_FILE = "train_log.jsonl"


@attrs.frozen
class TrainResult:
    """Summary of one :func:`train_diffusion` call.

    Attributes:
        directory: the output directory (checkpoint, state, log).
        step: total optimisation steps (all runs).
        loss: mean loss over the last logging window (None when no step ran).
        elapsed_s: total training seconds (all runs).
        resumed: whether this call continued an earlier run.
        shapes_used: training shapes used; shapes_skipped: those with too many parts.
    """

    directory: Path
    step: int
    loss: float | None
    elapsed_s: float
    resumed: bool
    shapes_used: int
    shapes_skipped: int


def usable_shapes(shapes: Sequence[PartShape], max_parts: int) -> tuple[list[PartShape], int]:
    """Shapes with 1..max_parts valid parts, and how many others were skipped."""
    kept = [s for s in shapes if 0 < s.n_valid <= max_parts]
    return kept, len(shapes) - len(kept)


def fit_z_std(shapes: Sequence[PartShape]) -> float:
    """Global standard deviation of all valid parts' codes (1.0 when degenerate)."""
    codes = np.concatenate([np.stack([p.z for p in s.parts if p.valid]) for s in shapes])
    std = float(codes.astype(np.float64).std())
    return std if math.isfinite(std) and std > 1e-8 else 1.0


def stacked_slots(config: DiffusionConfig, shapes: Sequence[PartShape]) -> tuple[np.ndarray, ...]:
    """:func:`shape_slots` of every shape, stacked: z (N, P, Z), g (N, P, 15), valid (N, P)."""
    slots = [shape_slots(shape, config.max_parts, config.latent_dim) for shape in shapes]
    return tuple(np.stack(arrays) for arrays in zip(*slots, strict=True))


def training_tokens(
    model: DiffusionModel, shapes: Sequence[PartShape]
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Rescaled clean tokens (N, P, D) float32, validity (N, P) bool and category
    embedding rows (N,) int64 of the training set (a shape whose category the model does
    not know, or an unconditional model: the "any category" row)."""
    config = model.config
    z, g, valid = stacked_slots(config, shapes)
    tokens = torch.from_numpy(model.scaling.to_tokens(z, g, valid)).to(torch.float32)
    rows = [shape.metadata.get(CATEGORY_KEY) for shape in shapes]
    categories = torch.tensor(
        [config.category_index(row if row in config.categories else None) for row in rows], dtype=torch.long
    )
    return tokens, torch.from_numpy(valid), categories


def shape_categories(shapes: Sequence[PartShape]) -> tuple[str, ...]:
    """Sorted distinct ``category`` metadata values of ``shapes`` (what a conditioned model learns)."""
    return tuple(sorted({str(s.metadata[CATEGORY_KEY]) for s in shapes if s.metadata.get(CATEGORY_KEY)}))


def is_real(shape: PartShape) -> bool:
    """Whether an encoded training shape came from a real mesh (its ``source`` metadata
    names no procedural generator; a shape without a source counts as real)."""
    return not is_procedural(str(shape.metadata.get("source", "")))


def sampling_weights(
    shapes: Sequence[PartShape], real_share: float | Mapping[str, float] | None
) -> torch.Tensor | None:
    """(N,) float64 draw probabilities of the training shapes, or None for uniform draws.

    Each category keeps its share of the set; inside a category holding both real and
    procedural shapes, the real ones together get ``real_share`` of its draws (a mapping:
    the share it names for the category; one it does not name is drawn evenly) and the
    procedural ones the rest, each evenly. A category with one source only keeps uniform
    draws.
    """
    if real_share is None:
        return None
    real = np.array([is_real(s) for s in shapes])
    groups = np.array([str(s.metadata.get(CATEGORY_KEY)) for s in shapes])
    weights = np.full(len(shapes), 1.0 / len(shapes))
    for group in np.unique(groups):
        share = real_share.get(group) if isinstance(real_share, Mapping) else real_share
        members = groups == group
        n_real, n_procedural = int((members & real).sum()), int((members & ~real).sum())
        if share is None or n_real == 0 or n_procedural == 0:
            continue
        mass = members.sum() / len(shapes)
        weights[members & real] = mass * share / n_real
        weights[members & ~real] = mass * (1.0 - share) / n_procedural
    return torch.from_numpy(weights / weights.sum())


def draw_timesteps(
    batch: int, steps: int, generator: torch.Generator, low_t_share: float = 0.0, low_t_max: int = 200
) -> torch.Tensor:
    """(batch,) int64 noise levels: uniform on ``1..steps``, except that each set with
    probability ``low_t_share`` gets one uniform on ``1..min(low_t_max, steps)``.

    With ``low_t_share == 0`` only the uniform draw is made, so ``generator`` advances
    exactly as it did before the option existed (old runs resume bit for bit).
    """
    t = torch.randint(1, steps + 1, (batch,), generator=generator)
    if low_t_share > 0:
        low = torch.randint(1, min(low_t_max, steps) + 1, (batch,), generator=generator)
        t = torch.where(torch.rand(batch, generator=generator) < low_t_share, low, t)
    return t


def diffusion_loss(
    model: DiffusionModel,
    x0: torch.Tensor,
    valid: torch.Tensor,
    generator: torch.Generator,
    scale_range: tuple[float, float] = (1.0, 1.0),
    padding_weight: float = 1.0,
    category: torch.Tensor | None = None,
    pose_weight: float = 1.0,
    low_t_share: float = 0.0,
    low_t_max: int = 200,
) -> torch.Tensor:
    """One batch's epsilon-prediction MSE.

    Args:
        model: the model (in train mode).
        x0: (B, P, D) clean rescaled tokens. valid: (B, P) bool.
        generator: source of t, noise and the random shape scale.
        scale_range: each shape's valid parts are scaled by ``U(low, high)`` first.
        padding_weight: weight of a padding token's error relative to a part's (the
            padding is one fixed token, easy to learn; the parts are what matters).
        category: (B,) int64 category embedding rows (None: unconditional).
        pose_weight: weight of the Gaussian columns' error against the other columns'.
        low_t_share: share of the batch (each set with this probability) whose step is
            drawn from ``1..low_t_max`` instead of ``1..T``; 0 draws no extra numbers,
            so a run without it consumes ``generator`` as before.
        low_t_max: largest step of those draws.
    Returns:
        scalar loss: the weighted mean over tokens of the per-token (column-weighted)
        mean squared error of the denoiser's output against its target (noise, clean
        tokens or v).
    """
    batch = x0.shape[0]
    low, high = scale_range
    factors = low + (high - low) * torch.rand(batch, generator=generator)
    x0 = model.scaling.scale_shapes(x0, torch.where(valid, factors[:, None], 1.0))
    t = draw_timesteps(batch, model.schedule.steps, generator, low_t_share, low_t_max)
    noise = torch.randn(x0.shape, generator=generator)
    x_t = model.schedule.q_sample(x0, t, noise)
    ab = model.schedule.alpha_bar[t].to(x0.dtype)[:, None, None]
    target = training_target(model.config.prediction, x0, noise, ab, model.token_rms)
    columns = torch.ones(x0.shape[-1], dtype=x0.dtype)
    columns[token_layout(model.config.latent_dim)["gaussian"]] = pose_weight
    per_token = ((model(x_t, t, category) - target) ** 2 * columns).sum(dim=-1) / columns.sum()
    weight = torch.where(valid, 1.0, padding_weight)
    return (per_token * weight).sum() / weight.sum()


def fit_log_radius(shapes: Sequence[PartShape]) -> dict[str, float]:
    """``log_radius_mean`` and ``log_radius_std`` of the valid parts' radii."""
    logs = np.log(np.concatenate([np.stack([p.g.radii for p in s.parts if p.valid]) for s in shapes]))
    std = float(logs.std())
    return {"log_radius_mean": float(logs.mean()), "log_radius_std": std if std > 1e-6 else 1.0}


def fit_token_rms(config: DiffusionConfig, shapes: Sequence[PartShape]) -> dict[str, float]:
    """Per column group RMS of the training tokens under ``config``'s rescaling (padding included)."""
    scaling = TokenScaling.from_config(config)
    z, g, valid = stacked_slots(config, shapes)
    return scaling.group_rms(scaling.to_tokens(z, g, valid))


def code_ranges(shapes: Sequence[PartShape]) -> dict[str, list[float]]:
    """Ranges of the training codes, stored with the checkpoint so that generated shapes
    can be checked against them: ``[min, max]`` of the valid-part count, the radii, the
    centre coordinates and ``|z|`` (the norm of a part's code)."""
    parts = [part for shape in shapes for part in shape.parts if part.valid]
    radii = np.stack([part.g.radii for part in parts])
    centers = np.stack([part.g.center for part in parts])
    norms = np.array([np.linalg.norm(part.z) for part in parts])
    counts = np.array([shape.n_valid for shape in shapes])
    return {
        name: [float(values.min()), float(values.max())]
        for name, values in (("parts", counts), ("radius", radii), ("center", centers), ("z_norm", norms))
    }


def _float_state(model: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in model.state_dict().items()}


def _config_mismatch(given: DiffusionConfig, saved: DiffusionConfig) -> list[str]:
    names = [f.name for f in attrs.fields(DiffusionConfig)]
    # filled in from the data when left None
    measured = {"z_std", "token_rms", "log_radius_mean", "log_radius_std"}
    return [
        n for n in names if getattr(given, n) != getattr(saved, n) and not (n in measured and getattr(given, n) is None)
    ]


def _append_log(path: Path, row: dict) -> None:
    with path.open("a", encoding="utf-8") as file:
        file.write(json.dumps(row, sort_keys=True) + "\n")


def train_diffusion(
    shapes: Sequence[PartShape],
    config: DiffusionConfig,
    out_dir: str | os.PathLike[str],
    minutes: float | None = None,
    seed: int = 0,
    train_config: DiffusionTrainConfig | None = None,
    max_steps: int | None = None,
    progress: bool = True,
    init_from: str | os.PathLike[str] | None = None,
) -> TrainResult:
    """Train (or continue training) the denoiser on encoded shapes.

    Args:
        shapes: the encoded training set; shapes with more than ``config.max_parts``
            valid parts are skipped (counted in the log and the result).
        config: the architecture; ``z_std=None`` is filled in from the data.
        out_dir: checkpoint directory; an existing training state there is resumed
            (its config must match ``config``).
        minutes: wall-clock budget of this call.
        seed: seeds weight initialisation, batches, timesteps and noise.
        train_config: optimisation settings (defaults: :class:`DiffusionTrainConfig`).
        max_steps: stop once the total step count reaches this.
        progress: show a tqdm bar.
        init_from: a diffusion checkpoint to start a new run from (fine-tuning, e.g. on
            the codes of a retrained autoencoder): its weights start both the raw and the
            averaged weights, and its measured token statistics (``z_std``, log radii) are
            kept, so the tokens mean what they meant to it; the optimiser, step count and
            warm-up start afresh. ``config`` must match its config (measured fields may be
            None). Ignored when ``out_dir`` already holds a run: that one is resumed, so
            the same call continues a fine-tune in sittings.
    Returns:
        :class:`TrainResult`. The EMA weights are in ``out_dir`` (``load_diffusion(out_dir)``).
    Raises:
        InvalidValueError: no usable shapes, neither ``minutes`` nor ``max_steps``, or a
            config that does not match the checkpoint being resumed or initialised from.
    """
    if minutes is None and max_steps is None:
        raise InvalidValueError("train_diffusion: give minutes and/or max_steps")
    train_config = train_config or DiffusionTrainConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data, skipped = usable_shapes(shapes, config.max_parts)
    if not data:
        raise InvalidValueError(f"train_diffusion: no shape has 1..{config.max_parts} valid parts")
    dims = {s.dim_z for s in data}
    if dims != {config.latent_dim}:
        raise InvalidValueError(f"train_diffusion: shapes have latent sizes {sorted(dims)}, config {config.latent_dim}")

    resumed = has_train_state(out)
    state: TrainState | None = None
    initial: dict[str, torch.Tensor] | None = None
    source_facts: dict = {}
    if resumed:
        init_from = None  # as in the autoencoder's training, a run to resume wins over init
    if init_from is not None:
        source_config, metadata = read_diffusion_config(init_from)
        mismatch = _config_mismatch(config, source_config)
        if mismatch:
            raise InvalidValueError(f"train_diffusion: {init_from} has a different config ({mismatch})")
        config = source_config
        initial = _float_state(load_diffusion(init_from))
        # The source's own lineage travels along, so a fine-tune of a fine-tune says so.
        source_facts = {key: metadata[key] for key in ("step", "elapsed_s", "init_from") if key in metadata}
    elif resumed:
        saved, _ = read_diffusion_config(out)
        mismatch = _config_mismatch(config, saved)
        if mismatch:
            raise InvalidValueError(f"train_diffusion: {out} holds a run with a different config ({mismatch})")
        config = saved
        state = load_train_state(out)
    else:
        if config.z_std is None:
            config = attrs.evolve(config, z_std=fit_z_std(data))
        if config.radii_encoding == "log" and config.log_radius_mean is None:
            config = attrs.evolve(config, **fit_log_radius(data))
        if config.prediction == "preconditioned" and config.token_rms is None:
            config = attrs.evolve(config, token_rms=fit_token_rms(config, data))

    with torch_run_state(seed=seed):
        model = DiffusionModel(config)
    optimizer = torch.optim.AdamW(
        model.parameters(), lr=train_config.learning_rate, weight_decay=train_config.weight_decay
    )
    generator = generator_for(seed)
    step, elapsed_before = 0, 0.0
    if state is not None:
        model.load_state_dict(state.weights)
        optimizer.load_state_dict(state.optimizer)
        generator.set_state(state.generator)
        step, elapsed_before = state.step, state.elapsed_s
    if initial is not None:
        model.load_state_dict(initial)
    ema = state.ema if state is not None else _float_state(model)
    model.train()

    tokens, valid, categories = training_tokens(model, data)
    draw_weights = sampling_weights(data, train_config.real_share)
    ranges = code_ranges(data)
    any_category = config.category_index(None)
    log_path = out / LOG_FILE
    info = {"train": train_config.to_dict(), "shapes_used": len(data), "shapes_skipped": skipped, "seed": seed}
    # What this run started from (this call's init, or what the resumed run recorded) stays
    # in ``info``, which the training state saves, so every later resume still knows it.
    if init_from is not None:
        info["init_from"] = {"checkpoint": str(init_from), **source_facts}
    elif state is not None and "init_from" in state.info:
        info["init_from"] = state.info["init_from"]
    _append_log(log_path, {"event": "resume" if resumed else "start", "step": step, **info})

    old_threads = torch.get_num_threads()
    if train_config.threads:
        torch.set_num_threads(train_config.threads)
    started = time.monotonic()
    deadline = None if minutes is None else started + 60.0 * minutes
    window: list[float] = []
    last_loss: float | None = None

    def elapsed() -> float:
        return elapsed_before + time.monotonic() - started

    def checkpoint() -> None:
        metadata = {"step": step, "loss": last_loss, "elapsed_s": elapsed(), "training_codes": ranges}
        if "init_from" in info:
            metadata["init_from"] = info["init_from"]
        save_diffusion(model, out, metadata=metadata, state=ema)
        save_train_state(
            TrainState(step, elapsed(), _float_state(model), ema, optimizer.state_dict(), generator.get_state(), info),
            out,
        )

    bar = tqdm(total=max_steps, initial=step, disable=not progress, desc="diffusion", unit="step")
    try:
        while (max_steps is None or step < max_steps) and (deadline is None or time.monotonic() < deadline):
            lr = train_config.learning_rate_at(step)
            for group in optimizer.param_groups:
                group["lr"] = lr
            if draw_weights is None:
                index = torch.randint(len(tokens), (min(train_config.batch_size, len(tokens)),), generator=generator)
            else:
                index = torch.multinomial(draw_weights, train_config.batch_size, replacement=True, generator=generator)
            category = None
            if config.categories:
                dropped = torch.rand(len(index), generator=generator) < train_config.category_dropout
                category = torch.where(dropped, any_category, categories[index])
            loss = diffusion_loss(
                model,
                tokens[index],
                valid[index],
                generator,
                train_config.scale_range,
                train_config.padding_weight,
                category,
                train_config.pose_weight,
                train_config.low_t_share,
                train_config.low_t_max,
            )
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), train_config.grad_clip)
            optimizer.step()
            decay = min(train_config.ema_decay, (1.0 + step) / (10.0 + step))
            with torch.no_grad():
                for name, value in model.state_dict().items():
                    if value.is_floating_point():
                        ema[name].lerp_(value, 1.0 - decay)
                    else:
                        ema[name].copy_(value)
            step += 1
            window.append(loss.item())
            bar.update(1)
            if step % train_config.log_every == 0:
                last_loss = float(np.mean(window))
                window.clear()
                bar.set_postfix(loss=f"{last_loss:.4f}")
                _append_log(log_path, {"step": step, "loss": last_loss, "lr": lr, "elapsed_s": round(elapsed(), 3)})
            if step % train_config.checkpoint_every == 0:
                checkpoint()
        if window:
            last_loss = float(np.mean(window))
            _append_log(log_path, {"step": step, "loss": last_loss, "lr": lr, "elapsed_s": round(elapsed(), 3)})
        checkpoint()
    finally:
        bar.close()
        torch.set_num_threads(old_threads)
    return TrainResult(out, step, last_loss, elapsed(), resumed, len(data), skipped)
