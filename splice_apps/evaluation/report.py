"""The evaluation report: reconstruction, editing fidelity, sequential robustness,
ablations and a qualitative figure, written as markdown + PNG under one folder.

Everything goes through the product path: a test record is encoded
(:func:`splice_neural.encoding.encode_record`), edited with the built-in ops through an
:class:`~splice_core.editor.Editor`, decoded by a backend and meshed coarse-to-fine.
Each decode's 64³ corner grid (exact in sign wherever the coarse-to-fine band holds,
see :mod:`splice_neural.meshing.coarse_to_fine`) doubles as the occupancy grid for IoU,
leakage and ghost, so one decode per shape state serves every metric.

Metrics (docs/architecture.md, "Evaluation protocol"):

* reconstruction: IoU (64³ over [-0.55, 0.55]³) against the record's exact occupancy;
  CD, EMD (exact assignment) and ACC ×1000 between mesh samples and the record's
  surface samples, each set normalised on its own and aligned by ICP. Floors: the
  ground truth's two disjoint halves of surface samples against each other
  (``sampling floor``), and the ground-truth occupancy re-meshed at the decoding
  resolution against the ground truth (``voxel floor``);
* editing: IoU and CD (world frame, no alignment: alignment would hide where a part
  went) against the exact edited ground truth; leakage (change in the untouched parts'
  region, :func:`~splice_neural.metrics.iou.leakage`); ghost (vacated volume still
  decoded, :func:`~splice_neural.metrics.iou.ghost_fraction`);
* sequential robustness: ten random move/rotate/scale edits in a row, IoU against the
  exact ground truth after each.
"""

from __future__ import annotations

import functools
import json
import time
from collections import defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from splice_apps.evaluation.edits import (
    DONOR,
    EVAL_OPS,
    EvalEdit,
    TruthPart,
    largest_part,
    make_edit,
    truth_parts,
    union_occupancy,
    union_surface,
)
from splice_core.backend import DECODING_BOX
from splice_neural.data.sources import is_procedural
from splice_neural.fidelity import TRUTHS
from splice_neural.meshing.corner_grid import GridLogits, GridSpec
from splice_neural.meshing.surface import extract_surface
from splice_neural.metrics.accuracy import accuracy_x1000
from splice_neural.metrics.chamfer import chamfer_distance_x1000
from splice_neural.metrics.emd import emd_x1000
from splice_neural.metrics.iou import ghost_fraction, iou, leakage, untouched_region
from splice_neural.metrics.normalize import icp, normalize_points
from splice_neural.metrics.sampling import sample_surface
from splice_ops.move import MoveOp
from splice_ops.rotate import RotateOp
from splice_ops.scale import ScaleOp

#: The grid of every decode and occupancy comparison.
BOUNDS = DECODING_BOX


@attrs.frozen
class ReportConfig:
    """What one report run covers.

    Attributes:
        resolution: decoding grid (cells per axis).
        real_per_category: real test shapes per category (None: all).
        procedural_per_category: procedural test shapes per category.
        n_points: surface samples per set for CD / ACC / ICP.
        n_emd: points per set for EMD (exact assignment).
        sequence_shapes, sequence_steps: sequential-robustness runs.
        figure_shapes: real test shapes in the qualitative figure.
        ops: the edits evaluated (a subset of ``EVAL_OPS``).
        floors: also compute the metric floors (they do not depend on the model).
        fit_seconds: also evaluate every shape after fitting its codes for this long
            (:mod:`splice_neural.fitting`; 0 = feed-forward only); the report shows the
            fitted rows beside the feed-forward ones, with the fitting time.
        truth: the ground truth every IoU, leakage and ghost is measured against:
            ``"voxels"`` (the nearest occupancy cell) or ``"surface"`` (the sub-voxel
            surface; needs a cache prepared with ``--distance-grids``), see
            :mod:`splice_apps.evaluation.edits`.
        seed: every random choice.
    """

    resolution: int = 64
    real_per_category: int | None = None
    procedural_per_category: int = 3
    n_points: int = 4096
    n_emd: int = 2048
    sequence_shapes: int = 3
    sequence_steps: int = 10
    figure_shapes: int = 2
    ops: tuple[str, ...] = EVAL_OPS
    floors: bool = True
    fit_seconds: float = 0.0
    truth: str = attrs.field(default="voxels", validator=attrs.validators.in_(TRUTHS))
    seed: int = 0


def ablation_config(cfg: ReportConfig) -> ReportConfig:
    """The cheaper protocol every ablation row shares: reconstruction and the move edit,
    three real shapes per category, one procedural, one edit sequence, no floors."""
    return attrs.evolve(
        cfg,
        real_per_category=min(3, cfg.real_per_category or 3),
        procedural_per_category=1,
        sequence_shapes=1,
        ops=("move",),
        floors=False,
    )


def quick_config() -> ReportConfig:
    """The test suite's configuration: tiny grids, one shape per group."""
    return ReportConfig(
        resolution=32,
        real_per_category=1,
        procedural_per_category=1,
        n_points=512,
        n_emd=128,
        sequence_shapes=1,
        sequence_steps=3,
        figure_shapes=1,
    )


# --- one decode ----------------------------------------------------------------------


@attrs.frozen(eq=False)
class DecodedGrid:
    """A decoded shape state: its mesh and its occupancy on the corner grid (flat bool)."""

    mesh: Any
    occupied: np.ndarray


def decode(backend: Any, shape: Any, resolution: int) -> DecodedGrid:
    from splice_neural.decoding import decode_mesh

    if shape.n_valid == 0:
        size = (resolution + 1) ** 3
        return DecodedGrid(mesh=None, occupied=np.zeros(size, dtype=bool))
    result = decode_mesh(shape, backend, resolution=resolution, bounds=BOUNDS)
    return DecodedGrid(mesh=result.mesh, occupied=(result.grid.volume > 0).reshape(-1))


@functools.lru_cache(maxsize=2)
def corner_points(resolution: int) -> np.ndarray:
    """((R+1)³, 3) the decoding grid's samples; computed once per resolution (read-only)."""
    spec = GridSpec(bounds=BOUNDS, resolution=resolution)
    points = spec.points(np.arange(spec.size))
    points.flags.writeable = False
    return points


def mesh_samples(mesh: Any, n: int, seed: int) -> np.ndarray | None:
    if mesh is None or len(mesh.faces) == 0:
        return None
    return sample_surface(mesh, n, seed)


def aligned_metrics(pred: np.ndarray | None, truth: np.ndarray, n_emd: int, seed: int) -> dict[str, float]:
    """CD / EMD / ACC ×1000 after normalising each set and ICP (docs/architecture.md, "Evaluation protocol")."""
    if pred is None:
        return {"cd": float("nan"), "emd": float("nan"), "acc": float("nan")}
    a = normalize_points(pred)[0]
    b = normalize_points(truth)[0]
    a, _ = icp(a, b)
    return {
        "cd": chamfer_distance_x1000(a, b),
        "emd": emd_x1000(a, b, n_points=min(n_emd, len(a), len(b)), seed=seed),
        "acc": accuracy_x1000(a, b),
    }


def split_samples(points: np.ndarray, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two disjoint random subsets of ``points`` of up to ``n`` each (two samplings of one surface)."""
    order = rng.permutation(len(points))
    half = min(n, len(points) // 2)
    return points[order[:half]], points[order[half : 2 * half]]


def make_editor(shape: Any, donor: tuple[Any, Any] | None = None, registry: Any | None = None) -> Any:
    """An editor on ``shape`` with the donor shape registered as the reference ``mix`` reads."""
    from splice_core.editor import Editor
    from splice_core.plugins import PluginRegistry

    editor = Editor(shape, registry=registry or PluginRegistry())
    if donor is not None:
        editor.add_reference(DONOR, donor[0])
    return editor


def apply_edit(
    op: str,
    shape: Any,
    record: Any,
    donor: tuple[Any, Any] | None,
    registry: Any | None = None,
    truth: str = "voxels",
) -> tuple[EvalEdit, Any]:
    """The evaluation's ``op`` run through the product's editor: (its ground truth, the edited shape)."""
    edit = make_edit(op, shape, record, donor, truth)
    editor = make_editor(shape, donor, registry)
    editor.apply(edit.op, **edit.params)
    return edit, editor.shape


# --- per shape -----------------------------------------------------------------------


def reconstruction_row(record: Any, cfg: ReportConfig, decoded: DecodedGrid) -> dict[str, float]:
    """IoU, CD / EMD / ACC of one decoded record, and (``cfg.floors``) the two floors."""
    rng = np.random.default_rng(cfg.seed)
    parts = truth_parts(record, cfg.truth)
    points = corner_points(cfg.resolution)
    truth = union_occupancy(parts, points)
    gt_a, gt_b = split_samples(np.asarray(record.surface_points, np.float64), cfg.n_points, rng)
    row = {"iou": iou(decoded.occupied, truth)}
    row |= aligned_metrics(mesh_samples(decoded.mesh, len(gt_a), cfg.seed), gt_a, cfg.n_emd, cfg.seed)
    if not cfg.floors:
        return row
    floor = aligned_metrics(gt_b, gt_a, cfg.n_emd, cfg.seed)
    row |= {f"{k}_sampling_floor": v for k, v in floor.items()}
    spec = GridSpec(bounds=BOUNDS, resolution=cfg.resolution)
    volume = np.where(truth, 1.0, -1.0).astype(np.float32).reshape(spec.shape)
    remeshed = extract_surface(GridLogits(spec=spec, volume=volume, evaluated=np.ones(spec.shape, bool), queries=0))
    voxel = aligned_metrics(mesh_samples(remeshed, len(gt_a), cfg.seed), gt_a, cfg.n_emd, cfg.seed)
    row |= {f"{k}_voxel_floor": v for k, v in voxel.items()}
    return row


def edit_row(
    backend: Any,
    shape: Any,
    record: Any,
    op: str,
    cfg: ReportConfig,
    before: DecodedGrid,
    donor: tuple[Any, Any] | None,
    registry: Any | None = None,
) -> dict[str, float]:
    """IoU, CD, leakage and ghost of one op on one record, against its exact ground truth."""
    edit, edited_shape = apply_edit(op, shape, record, donor, registry, cfg.truth)
    after = decode(backend, edited_shape, cfg.resolution)
    points = corner_points(cfg.resolution)
    final = union_occupancy(edit.truth, points)
    vacated = union_occupancy(edit.removed, points)
    edited = [edit.truth[i] for i in edit.edited]
    untouched = [p for i, p in enumerate(edit.truth) if i not in edit.edited]
    n = cfg.resolution + 1
    grid = (n, n, n)
    region = untouched_region(
        union_occupancy(untouched, points).reshape(grid),
        vacated.reshape(grid),
        union_occupancy(edited, points).reshape(grid),
    )
    row = {
        "iou": iou(after.occupied, final),
        "leakage": leakage(before.occupied.reshape(grid), after.occupied.reshape(grid), region),
        "ghost": ghost_fraction(after.occupied, vacated, final) if edit.removed else float("nan"),
    }
    truth_surface = union_surface(edit.truth)
    pred = mesh_samples(after.mesh, cfg.n_points, cfg.seed)
    idx = np.random.default_rng(cfg.seed).permutation(len(truth_surface))[: cfg.n_points]
    row["cd"] = float("nan") if pred is None else chamfer_distance_x1000(pred, truth_surface[idx])
    return row


def sequence_run(
    backend: Any, shape: Any, record: Any, cfg: ReportConfig, seed: int, registry: Any | None = None
) -> list[float]:
    """IoU against the exact ground truth after each of ``sequence_steps`` random edits."""
    from splice_core.geometry import axis_angle_to_matrix, similarity_matrix

    rng = np.random.default_rng(seed)
    parts = truth_parts(record, cfg.truth)
    transforms = [np.eye(4) for _ in parts]
    editor = make_editor(shape, registry=registry)
    points = corner_points(cfg.resolution)
    out = []
    for _ in range(cfg.sequence_steps):
        index = int(rng.integers(len(parts)))
        centre = np.asarray(editor.shape.parts[index].g.center, dtype=np.float64)
        op = (MoveOp, RotateOp, ScaleOp)[int(rng.integers(3))]
        if op is MoveOp:
            offset = rng.uniform(-0.08, 0.08, 3)
            offset = np.clip(centre + offset, -0.4, 0.4) - centre  # keep parts in the grid
            editor.apply(MoveOp.name, parts=index, offset=tuple(offset))
            step = similarity_matrix(1.0, np.eye(3), offset)
        elif op is RotateOp:
            degrees = float(rng.uniform(-25, 25))
            rot = axis_angle_to_matrix(np.array([0.0, 1.0, 0.0]), np.deg2rad(degrees))
            editor.apply(RotateOp.name, parts=index, axis=(0.0, 1.0, 0.0), degrees=degrees)
            step = similarity_matrix(1.0, rot, np.zeros(3), pivot=centre)
        else:
            factor = float(np.exp(rng.uniform(-0.2, 0.2)))
            editor.apply(ScaleOp.name, parts=index, factors=factor)
            step = similarity_matrix(factor, np.eye(3), np.zeros(3), pivot=centre)
        transforms[index] = step @ transforms[index]
        truth = union_occupancy([attrs.evolve(p, transform=t) for p, t in zip(parts, transforms, strict=True)], points)
        out.append(iou(decode(backend, editor.shape, cfg.resolution).occupied, truth))
    return out


# --- the whole report ----------------------------------------------------------------


def select_records(dataset: Any, cfg: ReportConfig) -> dict[str, list[int]]:
    """Group name -> dataset indices: ``real/<category>`` and ``procedural/<category>``."""
    groups: dict[str, list[int]] = defaultdict(list)
    for index, entry in enumerate(dataset.entries):
        kind = "procedural" if is_procedural(entry["source"]) else "real"
        group = f"{kind}/{entry['category']}"
        limit = cfg.procedural_per_category if kind == "procedural" else cfg.real_per_category
        if limit is None or len(groups[group]) < limit:
            groups[group].append(index)
    return dict(sorted(groups.items()))


def mean(rows: Sequence[dict[str, float]], key: str) -> float:
    values = [r[key] for r in rows if np.isfinite(r.get(key, np.nan))]
    return float(np.mean(values)) if values else float("nan")


def evaluate_model(
    backend: Any,
    dataset: Any,
    cfg: ReportConfig,
    progress: Callable[[str], None] | None = None,
    fit_seconds: float = 0.0,
) -> dict[str, Any]:
    """All numbers of the report for one backend (JSON-ready); with ``fit_seconds`` every
    shape (and donor) is fitted to its record first and the reconstruction rows get
    ``fit_seconds``."""
    from splice_core.plugins import PluginRegistry
    from splice_neural.encoding import encode_record
    from splice_neural.fitting import FitConfig, fit_shape

    model = backend.model
    timings: dict[int, tuple[float, float]] = {}

    def encode(index: int) -> Any:
        record = dataset[index]
        shape = encode_record(model, record)
        if fit_seconds > 0:
            result = fit_shape(model, shape, record, FitConfig(seconds=fit_seconds, seed=cfg.seed))
            shape, timings[index] = result.shape, (result.seconds, result.judge_seconds)
        return shape

    registry = PluginRegistry()
    groups = select_records(dataset, cfg)
    recon: dict[str, list[dict[str, float]]] = {}
    edits: dict[str, dict[str, list[dict[str, float]]]] = defaultdict(lambda: defaultdict(list))
    encoded: dict[int, tuple[Any, Any]] = {}
    for group, indices in groups.items():
        recon[group] = []
        kind = group.split("/")[0]
        for k, index in enumerate(indices):
            record = dataset[index]
            shape = encode(index)
            encoded[index] = (shape, record)
            before = decode(backend, shape, cfg.resolution)
            recon[group].append(reconstruction_row(record, cfg, before))
            if index in timings:
                recon[group][-1]["fit_seconds"], recon[group][-1]["fit_judge_seconds"] = timings[index]
            donor_index = indices[(k + 1) % len(indices)] if len(indices) > 1 else index
            donor = encoded.get(donor_index) or (encode(donor_index), dataset[donor_index])
            for op in cfg.ops:
                edits[kind][op].append(edit_row(backend, shape, record, op, cfg, before, donor, registry))
            if progress:
                progress(f"{group} {record.source}: iou {recon[group][-1]['iou']:.3f}")
    sequences = []
    real = [i for g, idx in groups.items() if g.startswith("real") for i in idx]
    real = (real or [i for idx in groups.values() for i in idx])[: cfg.sequence_shapes]
    for n, index in enumerate(real):
        shape, record = encoded[index]
        sequences.append(sequence_run(backend, shape, record, cfg, seed=cfg.seed + n, registry=registry))
    return {
        "reconstruction": {g: {k: mean(rows, k) for k in rows[0]} | {"shapes": len(rows)} for g, rows in recon.items()},
        "editing": {
            kind: {op: {k: mean(rows, k) for k in rows[0]} | {"shapes": len(rows)} for op, rows in per_op.items()}
            for kind, per_op in edits.items()
        },
        "sequence": sequences,
    }


def qualitative_figure(backend: Any, dataset: Any, cfg: ReportConfig, path: Path) -> Path:
    """Rows of real test shapes (the first shapes of a procedural-only cache); columns: reconstruction, then each op."""
    from PIL import Image, ImageDraw

    from splice_core.plugins import PluginRegistry
    from splice_neural.encoding import encode_record
    from splice_neural.render.camera import three_quarter_camera
    from splice_neural.render.picture import render_mesh, save_png

    registry = PluginRegistry()
    # real test shapes when the cache has them, else whatever it has (a procedural-only cache)
    real = [i for i, e in enumerate(dataset.entries) if not is_procedural(e["source"])]
    real = real or list(range(len(dataset)))
    chosen = real[: cfg.figure_shapes]
    tile = 192
    rows = []
    for k, index in enumerate(chosen):
        record = dataset[index]
        shape = encode_record(backend.model, record)
        donor_index = real[(k + 1) % len(real)]
        donor = (encode_record(backend.model, dataset[donor_index]), dataset[donor_index])
        edited = [(op, apply_edit(op, shape, record, donor, registry)[1]) for op in EVAL_OPS]
        states = [("reconstruction", shape), *edited]
        meshes = [(name, decode(backend, state, cfg.resolution).mesh) for name, state in states]
        shown = [m for _, m in meshes if m is not None and len(m.faces)]
        # one camera per row, framing every state, so moves and scales are visible
        bounds = np.array([np.min([m.bounds[0] for m in shown], axis=0), np.max([m.bounds[1] for m in shown], axis=0)])
        camera = three_quarter_camera(bounds)
        tiles = []
        for name, mesh in meshes:
            if mesh is not None and len(mesh.faces):
                image = render_mesh(mesh, size=(tile, tile), camera=camera)
            else:
                image = np.full((tile, tile, 3), 255, np.uint8)
            picture = Image.fromarray(image)
            ImageDraw.Draw(picture).text((6, 4), name, fill=(20, 20, 20))
            tiles.append(np.asarray(picture))
        rows.append(np.concatenate(tiles, axis=1))
    return save_png(np.concatenate(rows, axis=0), path)


def sequence_figure(runs: dict[str, list[list[float]]], path: Path) -> Path:
    from splice_neural.figures import new_figure

    fig = new_figure("the evaluation report's edit-sequence figure (splice eval --report)", figsize=(6, 3.5))
    ax = fig.subplots()
    for name, sequences in runs.items():
        if not sequences:
            continue
        values = np.array(sequences)
        steps = np.arange(1, values.shape[1] + 1)
        ax.plot(steps, values.mean(axis=0), marker="o", label=f"{name} (mean of {len(values)})")
        ax.fill_between(steps, values.min(axis=0), values.max(axis=0), alpha=0.2)
    ax.set_xlabel("edits applied")
    ax.set_ylabel("IoU vs exact ground truth")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def _fmt(value: float, digits: int = 3) -> str:
    return "–" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def fitted_name(name: str, cfg: ReportConfig) -> str:
    """The results key of the fitted evaluation of model ``name``."""
    return f"{name}, fitted {cfg.fit_seconds:g} s"


def fitted_lines(feed_forward: dict[str, Any], fitted: dict[str, Any], cfg: ReportConfig) -> list[str]:
    """The report section comparing feed-forward and fitted shapes, group by group and op by op."""
    lines = [
        f"## Fitted shapes (codes optimised {cfg.fit_seconds:g} s per shape against the shape itself)",
        "",
        "Each cell: feed-forward → fitted. Same shapes, protocol and edits as above; the donors of `mix` are "
        "fitted too.",
        "",
        "| group | shapes | IoU | CD | fit seconds (mean) | of which judging |",
        "|---|---|---|---|---|---|",
    ]
    for group, before in feed_forward["reconstruction"].items():
        after = fitted["reconstruction"].get(group, {})
        lines.append(
            f"| {group} | {before['shapes']} | {_fmt(before['iou'])} → {_fmt(after.get('iou', float('nan')))} | "
            f"{_fmt(before['cd'], 2)} → {_fmt(after.get('cd', float('nan')), 2)} | "
            f"{_fmt(after.get('fit_seconds', float('nan')), 1)} | "
            f"{_fmt(after.get('fit_judge_seconds', float('nan')), 1)} |"
        )
    lines += ["", "| kind | op | IoU | leakage | ghost |", "|---|---|---|---|---|"]
    for kind, per_op in feed_forward["editing"].items():
        for op, before in per_op.items():
            after = fitted["editing"].get(kind, {}).get(op, {})
            cells = [f"{_fmt(before[k])} → {_fmt(after.get(k, float('nan')))}" for k in ("iou", "leakage", "ghost")]
            lines.append(f"| {kind} | {op} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def markdown(results: dict[str, dict[str, Any]], cfg: ReportConfig, meta: dict[str, Any]) -> str:
    """The report text; ``results`` maps a model name (the first is the main one) to its numbers."""
    main_name = next(iter(results))
    main = results[main_name]
    lines = [
        f"# SPLICE evaluation report — `{main_name}`",
        "",
        f"Generated by `{meta['command']}` in {meta['seconds']:.0f} s on {meta['machine']}.",
        f"Decoding: {cfg.resolution}³ coarse-to-fine over [-0.55, 0.55]³, backend `{meta['backend']}`. "
        f"CD / ACC on {cfg.n_points} surface samples, EMD (exact assignment) on {cfg.n_emd}, all ×1000.",
        "Ground truth of every IoU, leakage and ghost: "
        + (
            "the sub-voxel surface of the records' signed distance grids (`--truth surface`)."
            if cfg.truth == "surface"
            else "the nearest occupancy cell (`--truth voxels`; fat by up to half a cell)."
        ),
        "",
        "## Reconstruction (test split)",
        "",
        "Each cell: model / sampling floor / voxel floor (ground truth re-meshed at the decoding resolution). "
        "Point sets normalised on their own and aligned by ICP.",
        "",
        "| group | shapes | IoU | CD | EMD | ACC |",
        "|---|---|---|---|---|---|",
    ]
    for group, row in main["reconstruction"].items():
        cells = [
            f"{_fmt(row[m], 2)} / {_fmt(row.get(m + '_sampling_floor', float('nan')), 2)} / "
            f"{_fmt(row.get(m + '_voxel_floor', float('nan')), 2)}"
            for m in ("cd", "emd", "acc")
        ]
        lines.append(f"| {group} | {row['shapes']} | {_fmt(row['iou'])} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "For reference, the paper's Table 1 (its own protocol, point counts and scale, which are not stated "
        "precisely enough to reproduce; note that our *sampling floor* alone exceeds its CD, so the scales "
        "differ): chair — SPAGHETTI 0.261 / 9.660 / 17.677, SPLICE 0.279 / 10.780 / 18.423, SPLICE without "
        "attention guidance 0.349 / 11.130 / 21.480; airplane — SPAGHETTI 0.090 / 7.046 / 8.587, SPLICE "
        "0.052 / 7.120 / 7.423 (CD / EMD / ACC). Compare ratios to the floors, not raw values.",
        "",
        "## Editing fidelity (the record's largest part)",
        "",
        "move 0.15 along x; rotate 30° about y; scale ×1.3; copy at +0.25 x; delete; mix = append a "
        "neighbouring test shape's largest part where it sits. IoU and CD (world frame, no alignment) "
        "against the exact edited ground truth; leakage = change in the untouched parts' region relative to "
        "their volume; ghost = fraction of the vacated volume still decoded.",
        "",
    ]
    for kind, per_op in main["editing"].items():
        lines += [f"### {kind}", "", "| op | shapes | IoU | CD | leakage | ghost |", "|---|---|---|---|---|---|"]
        for op, row in per_op.items():
            lines.append(
                f"| {op} | {row['shapes']} | {_fmt(row['iou'])} | {_fmt(row['cd'], 2)} | "
                f"{_fmt(row['leakage'])} | {_fmt(row['ghost'])} |"
            )
        lines.append("")
    fitted = results.get(fitted_name(main_name, cfg)) if cfg.fit_seconds > 0 else None
    if fitted is not None:
        lines += fitted_lines(main, fitted, cfg)
    lines += ["## Sequential robustness", "", "![sequential robustness](sequence.png)", ""]
    for name, res in {**results, **(meta.get("ablations") or {})}.items():
        if res["sequence"]:
            values = np.array(res["sequence"]).mean(axis=0)
            lines.append(f"- `{name}`: IoU after each edit " + ", ".join(f"{v:.3f}" for v in values))
    lines.append("")
    ablations = meta.get("ablations") or {}
    if ablations:
        acfg = meta["ablation_config"]
        lines += [
            "## Ablations (same training budget)",
            "",
            f"Each row is a separate training run of the same length; all rows share a cheaper protocol: "
            f"reconstruction and the move edit on {acfg['real_per_category']} real shapes per category and "
            f"{acfg['procedural_per_category']} procedural shape per category, one edit sequence.",
            "",
            "| model | recon IoU (real) | recon IoU (procedural) | CD (real) | move IoU | move ghost | "
            f"leakage (move) | IoU after {cfg.sequence_steps} edits |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for name, res in ablations.items():
            recon = res["reconstruction"]
            real_rows = [r for g, r in recon.items() if g.startswith("real")]
            proc_rows = [r for g, r in recon.items() if g.startswith("procedural")]
            move_real = res["editing"].get("real", {}).get("move", {})
            last = np.array(res["sequence"])[:, -1].mean() if res["sequence"] else float("nan")
            lines.append(
                f"| {name} | {_fmt(mean(real_rows, 'iou'))} | {_fmt(mean(proc_rows, 'iou'))} | "
                f"{_fmt(mean(real_rows, 'cd'), 2)} | {_fmt(move_real.get('iou', float('nan')))} | "
                f"{_fmt(move_real.get('ghost', float('nan')))} | {_fmt(move_real.get('leakage', float('nan')))} | "
                f"{_fmt(last)} |"
            )
        lines.append("")
        if meta.get("ablation_notes"):
            lines += [meta["ablation_notes"], ""]
    lines += ["## Qualitative (real test shapes)", "", "![before and after each op](qualitative.png)", ""]
    return "\n".join(lines)


def write_report(
    out_dir: str | Path,
    dataset: Any,
    backends: dict[str, Any],
    cfg: ReportConfig = ReportConfig(),
    ablation_backends: dict[str, Any] | None = None,
    command: str = "splice eval --report",
    progress: Callable[[str], None] | None = None,
    ablation_notes: str = "",
) -> Path:
    """Evaluate the main model (``backends``' one entry) with ``cfg`` and each ablation
    with :func:`ablation_config`, and write ``report.md``, ``results.json``,
    ``sequence.png`` and ``qualitative.png`` into ``out_dir``."""
    import platform

    from splice_core.atomic import write_text_atomic

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    main_name, main_backend = next(iter(backends.items()))
    results = {main_name: evaluate_model(main_backend, dataset, cfg, progress)}
    if cfg.fit_seconds > 0:
        results[fitted_name(main_name, cfg)] = evaluate_model(main_backend, dataset, cfg, progress, cfg.fit_seconds)
    acfg = ablation_config(cfg)
    ablations = {name: evaluate_model(b, dataset, acfg, progress) for name, b in (ablation_backends or {}).items()}
    qualitative_figure(main_backend, dataset, cfg, out / "qualitative.png")
    sequence_figure({name: r["sequence"] for name, r in {**results, **ablations}.items()}, out / "sequence.png")
    meta = {
        "command": command,
        "seconds": time.perf_counter() - start,
        "machine": f"{platform.processor() or platform.machine()}, {__import__('os').cpu_count()} CPUs",
        "backend": getattr(main_backend, "name", type(main_backend).__name__),
        "ablation_notes": ablation_notes,
        "ablation_config": attrs.asdict(acfg),
    }
    payload = {"config": attrs.asdict(cfg), "meta": meta, "results": results, "ablations": ablations}
    write_text_atomic(out / "results.json", json.dumps(payload, indent=2, default=float) + "\n")
    meta["ablations"] = ablations
    path = out / "report.md"
    write_text_atomic(path, markdown(results, cfg, meta))
    return path


__all__ = ["ReportConfig", "TruthPart", "evaluate_model", "largest_part", "quick_config", "write_report"]
