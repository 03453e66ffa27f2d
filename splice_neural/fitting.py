"""Fitting an imported shape: optimise the part codes against the shape itself.

A feed-forward encoder trained on a few dozen shapes draws a typical shape, not the
given one. At import the exact geometry is at hand, so (as DeepSDF and DualSDF do at
inference) every part's code ``z`` is optimised with the network frozen, against the
same targets training uses: balanced occupancy samples, uniform and near the surface,
of the imported parts (:func:`~splice_neural.data.record_query.sample_training_points`).
An L2 pull towards the encoder's codes keeps them where edits behave. Optionally the
poses get small corrections too (centre offsets and log-radius changes, pulled towards
the encoder's pose); rotations stay the encoder's.

Deterministic for a seed on one machine (the point pool is seeded; nothing else is
random). Stops on the time budget, the step budget, or when the loss stalls. At the end
the fit is judged (:attr:`FitConfig.judge`), and where it is not better the encoder's
codes are kept (``fit_kept`` says what was). The default judge is the mesh itself
(:mod:`splice_neural.fit_judge`): part by part, a fitted code is kept where it brings
the 64³ mesh closer to the imported surface, and the whole shape (encoder's, fitted or
mixed) closest to it is returned. The occupancy loss on held-out points (the other
judge) can fall while a thin leg breaks, since a broken leg mislabels little volume: on
8 real test shapes it kept 5 fits that made the mesh CD worse (psb_115 0.63 -> 2.41,
``docs/fitting/ab_december20b``).
"""

from __future__ import annotations

import json
import math
import time
from typing import Any

import attrs
import numpy as np
import torch
from attrs import validators as v

from splice_backends.hardware import bf16_where_native
from splice_core.errors import InvalidValueError
from splice_core.gaussian import Gaussian
from splice_core.geometry import PACKED_LAYOUT
from splice_core.shape import PartShape
from splice_neural.data.record_query import occupancy_at, sample_training_points, transformed_samples
from splice_neural.fit_budget import DEFAULT_FIT_SECONDS
from splice_neural.fit_judge import JUDGE_POINTS, judge_by_mesh
from splice_neural.train.losses import attention_guiding_loss

#: Distinct point batches drawn once: 24 cycled by the optimiser (sampling every step costs
#: more than a step) and one held out to judge the result.
POINT_POOL = 25
#: Where the cosine schedule ends, as a share of the starting learning rate.
COSINE_FINAL = 0.05
#: Jitter of :attr:`FitConfig.per_part_points` (shape units): about a third of a 64³ cell,
#: so that a part a few thousandths thick still gets inside points.
PART_POINT_SIGMA = 0.006
#: Exact surface samples per batch for :attr:`FitConfig.surface_weight`.
SURFACE_POINTS = 1024
#: Columns of a packed pose holding the centre.
CENTER = PACKED_LAYOUT["center"]


def _finite_positive(instance: Any, attribute: Any, value: float) -> None:
    if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
        raise InvalidValueError(f"fit {attribute.name}: expected a finite number > 0, got {value!r}")


def _finite_non_negative(instance: Any, attribute: Any, value: float) -> None:
    if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
        raise InvalidValueError(f"fit {attribute.name}: expected a finite number >= 0, got {value!r}")


@attrs.frozen(kw_only=True)
class FitConfig:
    """How long and how hard to fit.

    Attributes:
        seconds: wall-clock budget (> 0; default :data:`~splice_neural.fit_budget.DEFAULT_FIT_SECONDS`).
        max_steps: also stop after this many steps (0 = only the other criteria).
        lr: Adam learning rate of the codes.
        lr_schedule: ``"constant"``, or ``"cosine"``: every learning rate decays to
            :data:`COSINE_FINAL` of itself over the budget (the time budget, or the step
            budget when that comes first), so the last steps settle instead of jittering
            at the full rate.
        points: query points per step (half inside, half outside, like training).
        surface_share: share of the candidate points drawn near the surface.
        surface_sigma: standard deviation of the jitter of those points (shape units;
            training's is 0.02). Tightening it to 0.008 did not keep thin legs from
            eroding and lowered IoU and CD on 8 real test shapes
            (``docs/fitting/ab_december20b``).
        per_part_points: extra points per part and batch, drawn within
            :data:`PART_POINT_SIGMA` of that part's own surface samples and labelled like
            the rest, so that every part, however thin or small, is supervised at its
            surface (0: off; the other points fall on parts in proportion to their area).
            96 a part was no better on 8 real test shapes (``docs/fitting/ab_december20b``).
        surface_weight: weight of a level-set term: the mean ``|logit|`` at
            :data:`SURFACE_POINTS` of the record's own surface samples per batch (moved
            with their part in a moved batch), so that the decoded surface passes
            through the true one. The occupancy term alone lets a leg thinner than the
            decoder can draw break (breaking it mislabels fewer points than keeping it
            fat); a broken leg leaves its surface samples far outside (0: off). On 8
            real test shapes, 30 s each, 0.2 kept psb_115's legs (mesh CD 2.41 -> 0.67)
            and with the mesh judge gave IoU 0.599, CD 1.40, ghost 0.263 against 0.559,
            1.39, 0.306 without it (``docs/fitting/ab_december20c``).
        z_prior_weight: weight of the mean squared distance to the encoder's codes.
        fit_pose: also fit centre offsets and log-radius changes.
        pose_lr: their learning rate.
        pose_prior_weight: weight of their squared size (offsets in radii).
        stall_steps: stop when the smoothed loss has not improved by 0.5% for this many steps.
        moved_share: share of the point batches in which one random part is moved by
            ``move_distance`` (its pose and its targets alike), so that a part's code
            only describes that part: fitting the shape in place alone lets the
            neighbours' codes fill a part's volume, which then stays behind (a ghost)
            when the part is moved.
        move_distance: length of those moves (shape units).
        moved_choice: which part a moved batch moves: ``"uniform"`` (every part alike) or
            ``"volume"`` (in proportion to its occupied volume, since the ghost a move
            leaves is a share of the part's volume: with uniform picks a 19-part chair's
            seat is moved in about one batch of the pool).
        attention_weight: weight of the attention-guiding term (training's
            :func:`~splice_neural.train.losses.attention_guiding_loss`: every inside
            point's attention pulled towards the part it belongs to), so that a part's
            volume stays described by that part's code and not by its neighbours'.
            Relative to the occupancy term this is training's own balance (0.1 against
            10) at 0.01.
        targets: how the fit's points are labelled: ``"surface"`` by the record's signed
            distance grids (the sub-voxel surface, as training with ``subvoxel_targets``
            does; the record must have them), ``"voxels"`` by the nearest occupancy
            cell, ``"auto"`` (default) the surface when the record has distance grids
            (``encode_mesh`` builds them for a fit). Measured against the surface truth
            on six real test shapes, 30 s each: voxel targets took IoU 0.485 -> 0.455 and
            the move ghost 0.371 -> 0.396, surface targets 0.485 -> 0.596 and 0.371 ->
            0.307 (``docs/fitting/ab_december2``). The voxel truth is fat, and fitting to
            it fattens every part.
        judge: what decides at the end which codes are kept: ``"surface"`` (default)
            the meshes, part by part (:func:`~splice_neural.fit_judge.judge_by_mesh`:
            two or three 64³ meshes after the budget, a second or two on a 19-part
            chair); ``"loss"`` the occupancy loss on a batch of points the optimiser
            never saw (all fitted codes or none).
        bf16: run the network under bf16 autocast where the device has bf16 matrix
            units (AMX / AVX-512-BF16, CUDA); fp32 elsewhere, where emulated bf16 is
            about 10× slower (on an AVX2 CPU a 10 s fit of partnet_2320 made 2 steps in
            bf16 against 43 in fp32). ``fit_precision`` in the metadata says which ran.
        seed: seeds the point pool.
    """

    seconds: float = attrs.field(default=DEFAULT_FIT_SECONDS, validator=_finite_positive)
    max_steps: int = attrs.field(default=0, validator=v.ge(0))
    lr: float = attrs.field(default=3e-2, validator=_finite_positive)
    lr_schedule: str = attrs.field(default="constant", validator=v.in_(("constant", "cosine")))
    points: int = attrs.field(default=6144, validator=v.ge(16))
    surface_share: float = attrs.field(default=0.6, validator=[v.ge(0.0), v.le(1.0)])
    surface_sigma: float = attrs.field(default=0.02, validator=_finite_positive)
    per_part_points: int = attrs.field(default=0, validator=v.ge(0))
    surface_weight: float = attrs.field(default=0.2, validator=_finite_non_negative)
    z_prior_weight: float = attrs.field(default=1e-2, validator=v.ge(0.0))
    fit_pose: bool = False
    pose_lr: float = attrs.field(default=3e-3, validator=_finite_positive)
    pose_prior_weight: float = attrs.field(default=1.0, validator=v.ge(0.0))
    stall_steps: int = attrs.field(default=80, validator=v.ge(1))
    moved_share: float = attrs.field(default=0.4, validator=[v.ge(0.0), v.le(1.0)])
    move_distance: float = attrs.field(default=0.15, validator=_finite_positive)
    moved_choice: str = attrs.field(default="uniform", validator=v.in_(("uniform", "volume")))
    attention_weight: float = attrs.field(default=0.0, validator=v.ge(0.0))
    targets: str = attrs.field(default="auto", validator=v.in_(("auto", "surface", "voxels")))
    judge: str = attrs.field(default="surface", validator=v.in_(("surface", "loss")))
    bf16: bool = True
    seed: int = 0


@attrs.frozen(eq=False)
class PointBatch:
    """One batch of the fit's point pool.

    Attributes:
        points: (1, N, 3) query points; occupancy: (1, N) their targets; part: (1, N)
            int64 part of each point (-1 outside).
        moved: ``(part, (3,) offset)`` when the batch shows that part moved, else None.
        surface: (1, S, 3) exact surface samples of the (moved) shape when
            :attr:`FitConfig.surface_weight` is on, else None.
    """

    points: torch.Tensor
    occupancy: torch.Tensor
    part: torch.Tensor
    moved: tuple[int, torch.Tensor] | None = None
    surface: torch.Tensor | None = None


@attrs.frozen
class FitResult:
    """A fitted shape and how the fit went (also in ``shape.metadata``, as text like every
    metadata value: ``fit_seconds`` (judging included), ``fit_judge_seconds``,
    ``fit_budget_seconds``, ``fit_steps``, ``fit_initial_loss``, ``fit_final_loss``,
    ``fit_stopped``, ``fit_kept``, the judge's distances, ``fit_config`` as JSON)."""

    shape: PartShape
    steps: int
    seconds: float
    initial_loss: float
    final_loss: float
    stopped: str  # "time" | "steps" | "stalled"
    judge_seconds: float = 0.0  # of ``seconds``, spent judging the fit after its budget


def fit_shape(
    model: Any, shape: PartShape, record: Any, config: FitConfig | None = None, progress: bool = False
) -> FitResult:
    """Fit ``shape`` (the encoder's output for ``record``) to ``record``'s geometry.

    Args:
        model: a :class:`~splice_neural.model.network.SpliceModel` (left unchanged).
        shape: the encoded shape; part ``i`` must be record part ``i`` (as
            :func:`~splice_neural.encoding.encode_record` makes it).
        record: the :class:`~splice_neural.data.record.TrainingRecord` of the imported mesh.
        config: budgets and weights (default :class:`FitConfig`).
        progress: show a tqdm bar on a terminal (stderr).
    Returns:
        :class:`FitResult`; its shape has the fitted codes (and poses), the same labels,
        and the fit's record in its metadata (see :class:`FitResult`).
    Raises:
        InvalidValueError: shape and record disagree on the parts.
    """
    config = config or FitConfig()
    if len(shape) != record.n_parts:
        raise InvalidValueError(f"fit: the shape has {len(shape)} parts, the record {record.n_parts}")
    has_distances = getattr(record, "distance_grids", None) is not None
    if config.targets == "surface" and not has_distances:
        raise InvalidValueError(
            f"fit: targets 'surface' need the record's signed distance grids, and {record.source or 'this record'} "
            "has none (build it with distance_grids=True, or prepare the cache with --distance-grids)"
        )
    surface = config.targets == "surface" or (config.targets == "auto" and has_distances)
    device = next(model.parameters()).device
    bf16 = bf16_where_native(config.bf16, device)
    z0, g0, valid = shape.to_padded()
    z0 = torch.as_tensor(z0, dtype=torch.float32, device=device)[None]
    g0 = torch.as_tensor(g0, dtype=torch.float32, device=device)[None]
    valid = torch.as_tensor(valid, dtype=torch.bool, device=device)[None]
    z = z0.clone().requires_grad_(True)
    offset = torch.zeros(1, len(shape), 3, device=device, requires_grad=config.fit_pose)
    log_scale = torch.zeros(1, len(shape), 3, device=device, requires_grad=config.fit_pose)
    groups = [{"params": [z], "lr": config.lr}]
    if config.fit_pose:
        groups.append({"params": [offset, log_scale], "lr": config.pose_lr})
    optimizer = torch.optim.Adam(groups)
    pool = _point_pool(record, config, device, surface)
    held_out = pool.pop()  # judges the result; never trained on

    def held_out_loss(codes: torch.Tensor, poses: torch.Tensor) -> float:
        points, occupancy = held_out.points, held_out.occupancy
        with torch.no_grad(), torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            logits, _ = model.decode(model.embed(codes, poses, valid), valid, points)
        return float(torch.nn.functional.binary_cross_entropy_with_logits(logits.float(), occupancy))

    flags = [p.requires_grad for p in model.parameters()]
    was_training = model.training
    model.eval().requires_grad_(False)
    bar = _progress_bar(progress, config)
    start = time.monotonic()
    before = held_out_loss(z0, g0)
    steps, smoothed, best, best_step, initial, last = 0, None, float("inf"), 0, float("nan"), float("nan")
    stopped = "time"
    try:
        while True:
            # At least one step, however busy the machine: a fit that stopped before its
            # first step (the held-out loss alone can eat a small budget) fitted nothing.
            if steps and time.monotonic() - start >= config.seconds:
                stopped = "time"
                break
            if config.max_steps and steps >= config.max_steps:
                stopped = "steps"
                break
            if config.lr_schedule == "cosine":
                _set_cosine_rate(optimizer, _budget_share(config, time.monotonic() - start, steps))
            batch = pool[steps % len(pool)]
            g = _corrected_pose(g0, offset, log_scale) if config.fit_pose else g0
            data, loss, attention = batch_loss(model, z, z0, g, valid, batch, config, bf16)
            if config.attention_weight > 0:
                guide = attention_guiding_loss(attention, batch.part, batch.occupancy > 0.5)
                loss = loss + config.attention_weight * guide
            if config.fit_pose:
                loss = loss + config.pose_prior_weight * (offset.pow(2).mean() + log_scale.pow(2).mean())
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            steps += 1
            last = float(data.detach())
            if steps == 1:
                initial = last
            smoothed = last if smoothed is None else 0.9 * smoothed + 0.1 * last
            if smoothed < best * 0.995:
                best, best_step = smoothed, steps
            elif steps - best_step >= config.stall_steps:
                stopped = "stalled"
                break
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{last:.4f}")
    finally:
        for parameter, flag in zip(model.parameters(), flags, strict=True):
            parameter.requires_grad_(flag)
        model.train(was_training)
        if bar is not None:
            bar.close()
    with torch.no_grad():
        g_fit = _corrected_pose(g0, offset, log_scale) if config.fit_pose else g0
    was_training = model.training
    model.eval()
    try:
        after = held_out_loss(z.detach(), g_fit)
    finally:
        model.train(was_training)
    candidate = _shape_with(shape, z.detach()[0].cpu().numpy(), g_fit[0].cpu().numpy() if config.fit_pose else None)
    verdict: dict[str, str] = {}
    fitted, judge_seconds = shape, 0.0
    if steps == 0:  # the budget ran out before a step: nothing to judge
        kept = "encoder"
    elif config.judge == "surface" and len(record.surface_points):
        judge_start = time.monotonic()
        order = np.random.default_rng(config.seed).permutation(len(record.surface_points))[:JUDGE_POINTS]
        judged = judge_by_mesh(
            _judge_backend(model, device, bf16),
            shape,
            candidate,
            np.asarray(record.surface_points, dtype=np.float64)[order],
            np.asarray(record.surface_part)[order],
            seed=config.seed,
        )
        fitted, kept = judged.shape, judged.choice
        verdict["fit_surface_distance"] = f"{judged.distances['encoder']:.6f} -> {judged.distances[kept]:.6f}"
        verdict["fit_parts_fitted"] = f"{len(judged.fitted_parts)} of {shape.n_valid}"
        verdict["fit_mesh_distances"] = json.dumps({k: round(v, 7) for k, v in judged.distances.items()})
        judge_seconds = time.monotonic() - judge_start
    else:
        kept = "fitted" if after < before else "encoder"
        fitted = candidate if kept == "fitted" else shape
    seconds = time.monotonic() - start
    summary = {
        "fit_seconds": round(seconds, 2),
        "fit_judge_seconds": round(judge_seconds, 2),
        "fit_budget_seconds": float(config.seconds),
        "fit_steps": steps,
        "fit_initial_loss": round(initial, 5),
        "fit_final_loss": round(last, 5),
        "fit_stopped": stopped,
        "fit_targets": "surface" if surface else "voxels",
        "fit_kept": kept,
        "fit_held_out_loss": f"{before:.5f} -> {after:.5f}",
        "fit_judge": config.judge,
        "fit_precision": "bf16" if bf16 else "fp32",
        **verdict,
        "fit_config": json.dumps(attrs.asdict(config), sort_keys=True),
    }
    return FitResult(fitted.with_metadata(**summary), steps, seconds, initial, last, stopped, judge_seconds)


def batch_loss(
    model: Any,
    z: torch.Tensor,
    z0: torch.Tensor,
    g: torch.Tensor,
    valid: torch.Tensor,
    batch: PointBatch,
    config: FitConfig,
    bf16: bool,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One fitting step's loss on ``batch``, before the optional attention and pose terms.

    Args:
        z, z0: (1, P, Z) codes and the encoder's; g: (1, P, 15) packed poses, the batch's
            moved part (if any) not yet moved; valid: (1, P).
    Returns:
        (occupancy BCE, that + the z prior + the level-set term, attention (1, N, P) at
        the batch's occupancy points).
    """
    if batch.moved is not None:
        g = g.clone()
        g[0, batch.moved[0], CENTER] += batch.moved[1]
    queries = batch.points if batch.surface is None else torch.cat([batch.points, batch.surface], dim=1)
    with torch.autocast(g.device.type, dtype=torch.bfloat16, enabled=bf16):
        every, attention = model.decode(model.embed(z, g, valid), valid, queries)
    count = batch.points.shape[1]
    data = torch.nn.functional.binary_cross_entropy_with_logits(every[:, :count].float(), batch.occupancy)
    loss = data + config.z_prior_weight * (z - z0).pow(2).mean()
    if batch.surface is not None:
        loss = loss + config.surface_weight * every[:, count:].float().abs().mean()
    return data, loss, attention[:, :count]


def _judge_backend(model: Any, device: torch.device, bf16: bool) -> Any:
    """An eager backend around ``model`` for the judge's meshes (bf16 where the fit ran
    bf16 and the CPU has it)."""
    from splice_neural.decoding import make_backend

    precision = "auto" if bf16 and device.type == "cpu" else "fp32"
    return make_backend("eager", model=model, device=str(device), precision=precision)


def _budget_share(config: FitConfig, seconds: float, steps: int) -> float:
    """How much of the fit's budget is spent, in [0, 1]: the larger of time and steps."""
    share = seconds / config.seconds
    if config.max_steps:
        share = max(share, steps / config.max_steps)
    return min(share, 1.0)


def _set_cosine_rate(optimizer: torch.optim.Optimizer, share: float) -> None:
    """Every group's rate at ``share`` of a cosine from its ``initial_lr`` to :data:`COSINE_FINAL` of it."""
    factor = COSINE_FINAL + (1.0 - COSINE_FINAL) * 0.5 * (1.0 + math.cos(math.pi * share))
    for group in optimizer.param_groups:
        group.setdefault("initial_lr", group["lr"])
        group["lr"] = group["initial_lr"] * factor


def _volume_odds(record: Any) -> np.ndarray | None:
    """(P,) each part's share of the occupied cells (None when there are none)."""
    volumes = record.occupancy_grids.reshape(record.n_parts, -1).sum(axis=1).astype(np.float64)
    return volumes / volumes.sum() if volumes.sum() > 0 else None


def _point_pool(record: Any, config: FitConfig, device: torch.device, surface: bool = False) -> list[PointBatch]:
    """:data:`POINT_POOL` seeded point batches (:class:`PointBatch`) of balanced targets.
    The last batch, the held-out one, is never moved. ``surface``: labels from the
    signed distance grids."""
    rng = np.random.default_rng(config.seed)
    n_surface = int(round(config.points * config.surface_share))
    n_moved = int(round(config.moved_share * (POINT_POOL - 1))) if record.n_parts > 1 else 0
    odds = _volume_odds(record) if config.moved_choice == "volume" else None
    pool = []
    for index in range(POINT_POOL):
        transforms, moved = None, None
        if index < n_moved:
            part = int(rng.choice(record.n_parts, p=odds)) if odds is not None else int(rng.integers(record.n_parts))
            direction = rng.normal(size=3)
            shift = config.move_distance * direction / np.linalg.norm(direction)
            transforms = np.tile(np.eye(4), (record.n_parts, 1, 1))
            transforms[part, :3, 3] = shift
            moved = (part, torch.tensor(shift, dtype=torch.float32, device=device))
        points, occupancy, part_of_point = sample_training_points(
            record,
            rng,
            part_transforms=transforms,
            n_uniform=config.points - n_surface,
            n_surface=n_surface,
            sigma=config.surface_sigma,
            use_distance=surface,
        )
        wants_samples = config.per_part_points or (config.surface_weight > 0 and len(record.surface_points))
        samples = transformed_samples(record, transforms) if wants_samples else None  # the (moved) surface
        if config.per_part_points:
            extra = _per_part_points(record, rng, samples, transforms, config.per_part_points, surface)
            points, occupancy, part_of_point = (
                np.concatenate(pair) for pair in zip((points, occupancy, part_of_point), extra, strict=True)
            )
        tensors = (torch.from_numpy(a)[None].to(device) for a in (points, occupancy, part_of_point))
        on_surface = None
        if config.surface_weight > 0 and len(record.surface_points):
            chosen = samples[rng.integers(0, len(samples), SURFACE_POINTS)].astype(np.float32)
            on_surface = torch.from_numpy(chosen)[None].to(device)
        pool.append(PointBatch(*tensors, moved=moved, surface=on_surface))
    return pool


def _per_part_points(
    record: Any,
    rng: np.random.Generator,
    samples: np.ndarray,
    transforms: np.ndarray | None,
    count: int,
    surface: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``count`` points per part within :data:`PART_POINT_SIGMA` of its (moved) surface
    ``samples`` ((M', 3), :func:`transformed_samples` of ``transforms``): (M, 3) float32
    points, (M,) float32 occupancy, (M,) int64 owning part (-1 outside)."""
    starts = np.searchsorted(record.surface_part, np.arange(record.n_parts + 1))
    chosen = [
        samples[rng.integers(starts[p], starts[p + 1], count)]
        for p in range(record.n_parts)
        if starts[p + 1] > starts[p]
    ]
    if not chosen:
        return np.zeros((0, 3), np.float32), np.zeros(0, np.float32), np.zeros(0, np.int64)
    base = np.concatenate(chosen)
    points = base + rng.normal(0.0, PART_POINT_SIGMA, base.shape)
    occupancy, part = occupancy_at(record, points, transforms, use_distance=surface)  # part: -1 outside
    return points.astype(np.float32), occupancy.astype(np.float32), part.astype(np.int64)


def _corrected_pose(g0: torch.Tensor, offset: torch.Tensor, log_scale: torch.Tensor) -> torch.Tensor:
    """(1, P, 15) packed poses with centres moved by ``offset`` radii and radii scaled by exp(log_scale)."""
    radii = g0[..., 3:6]
    return torch.cat([g0[..., 0:3] + offset * radii, radii * torch.exp(log_scale), g0[..., 6:15]], dim=-1)


def _shape_with(shape: PartShape, z: np.ndarray, packed: np.ndarray | None) -> PartShape:
    """``shape`` with every part's code replaced (and, given ``packed`` (P, 15), its centre and radii)."""
    replacements = {}
    for index, part in enumerate(shape.parts):
        new = attrs.evolve(part, z=z[index].astype(np.float32))
        if packed is not None:
            fitted = Gaussian.from_packed(packed[index].astype(np.float64))
            new = new.with_pose(Gaussian(center=fitted.center, radii=fitted.radii, rotation=part.g.rotation))
        replacements[index] = new
    return shape.replace_parts(replacements)


def _progress_bar(progress: bool, config: FitConfig) -> Any:
    if not progress:
        return None
    from tqdm import tqdm

    # disable=None: silent when stderr is not a terminal
    return tqdm(total=config.max_steps or None, desc=f"fitting ({config.seconds:g} s)", unit="step", disable=None)
