"""Reconstruction and editing fidelity of a checkpoint, at 64³, printed as JSON.

For each held-out record (the real test split per category, and procedural test shapes):

* ``iou``: volumetric IoU of the decoded shape against the record's ground truth;
* ``move`` / ``rotate`` / ``scale``: the protocol of :mod:`splice_neural.fidelity` (the
  part with most voxels moved 0.15 along x towards the centre line, rotated 30° about y,
  or scaled ×1.3 about its centre); IoU of the decoded edit against the exact edited
  ground truth ``OR_i occ_i(T_i⁻¹ x)``;
* ``ghost``: after the move, the fraction of the part's vacated volume (not covered by
  the edited ground truth) still decoded as occupied.

``--truth surface`` measures against the sub-voxel surface of the signed distance grids
instead of the nearest occupancy cell (see :mod:`splice_neural.fidelity`).

Usage: ``splice eval --data cache/data [--checkpoint DIR] [--procedural 40]`` (or
``python benchmarks/reconstruction.py`` with the same arguments). With ``--diffusion DIR
--out OUTDIR`` it evaluates a diffusion checkpoint instead
(:mod:`splice_apps.evaluation.diffusion_eval`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import defaultdict
from typing import Any

import numpy as np

from splice_neural.data.sources import is_procedural

RESOLUTION = 64


def evaluate_record(
    model, record, bf16: bool, grid_sample: int | None = None, seed: int = 0, truth: str = "voxels"
) -> dict[str, float]:
    """IoU of the reconstruction and of each edit, and the ghost fraction after the move
    (:func:`splice_neural.fidelity.evaluate_record` at 64³, against ``truth``)."""
    from splice_neural.fidelity import evaluate_record as evaluate_fidelity

    return evaluate_fidelity(model, record, RESOLUTION, bf16=bf16, grid_sample=grid_sample, seed=seed, truth=truth)


def bf16_wanted(args: argparse.Namespace) -> bool:
    """bf16 autocast for the evaluation's decodes: unless ``--fp32``, and only where the
    CPU has bf16 matrix units (elsewhere emulated bf16 is about 10x slower than fp32)."""
    import torch

    from splice_backends.hardware import bf16_where_native

    return bf16_where_native(not args.fp32, torch.device("cpu"))


def summarize(rows: list[dict[str, float]]) -> dict[str, float]:
    keys = rows[0].keys()
    return {k: round(float(np.nanmean([r[k] for r in rows])), 4) for k in keys} | {"shapes": len(rows)}


def evaluation_order(entries: list[dict], n_procedural: int) -> list[int]:
    """Indices to evaluate: every real entry, then ``n_procedural`` procedural ones taken
    round-robin over categories (the manifest lists them category by category)."""
    real = [i for i, e in enumerate(entries) if not is_procedural(e["source"])]
    by_category: dict[str, list[int]] = defaultdict(list)
    for i, e in enumerate(entries):
        if is_procedural(e["source"]):
            by_category[e["category"]].append(i)
    procedural: list[int] = []
    queues = [list(v) for _, v in sorted(by_category.items())]
    while len(procedural) < n_procedural and any(queues):
        for queue in queues:
            if queue and len(procedural) < n_procedural:
                procedural.append(queue.pop(0))
    return real + sorted(procedural)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", required=True, help="prepared dataset folder (splice data prepare)")
    parser.add_argument(
        "--checkpoint",
        default=None,
        help="checkpoint folder, or a bundled one by name: default, fast (default: default)",
    )
    parser.add_argument(
        "--procedural", type=int, default=40, help="procedural test shapes to evaluate, spread over the categories"
    )
    parser.add_argument(
        "--fp32",
        action="store_true",
        help="decode in fp32 instead of bf16 autocast (bf16 runs only where the CPU has AMX or AVX-512-BF16)",
    )
    parser.add_argument(
        "--out", default=None, help="also write the JSON report to this file (with --diffusion: the output folder)"
    )
    parser.add_argument(
        "--rotation",
        action="store_true",
        help="also run the rotation check (largest part turned 30/60/90° about x, y, z; "
        "median angle between expected and decoded principal axes, per angle)",
    )
    parser.add_argument(
        "--rotation-resolution", type=int, default=48, metavar="R", help="grid of the rotation check (default 48)"
    )
    parser.add_argument(
        "--grid-sample",
        type=int,
        default=None,
        metavar="N",
        help="estimate the 64³ metrics on N random grid points per shape (default: the full grid)",
    )
    parser.add_argument(
        "--truth",
        choices=("voxels", "surface"),
        default="voxels",
        help="ground truth: the nearest occupancy cell (default, fat by up to half a cell) or the "
        "sub-voxel surface of the signed distance grids (needs a cache prepared with --distance-grids)",
    )
    report = parser.add_argument_group(
        "report",
        "with --report: the full markdown report (reconstruction CD/EMD/ACC with floors, editing "
        "fidelity of every op, sequential robustness, ablations, qualitative figure)",
    )
    report.add_argument("--report", default=None, metavar="DIR", help="write report.md, results.json and PNGs here")
    report.add_argument(
        "--ablation",
        action="append",
        default=[],
        metavar="NAME=CHECKPOINT",
        help="also evaluate this checkpoint as an ablation row (repeatable)",
    )
    report.add_argument("--ablation-notes", default="", help="text placed under the ablation table")
    report.add_argument(
        "--real", type=int, default=None, metavar="N", help="real test shapes per category (default all)"
    )
    report.add_argument(
        "--procedural-per-category",
        type=int,
        default=3,
        metavar="N",
        help="procedural test shapes per category in the report (default 3)",
    )
    report.add_argument("--quick", action="store_true", help="tiny grids and one shape per group (a smoke test)")
    report.add_argument(
        "--fit",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="also evaluate every shape fitted for SECONDS (fitted rows beside the feed-forward ones)",
    )
    diffusion = parser.add_argument_group(
        "diffusion",
        "with --diffusion: refine, generation, extreme-edit repair and completion of a diffusion "
        "checkpoint, decoded by --checkpoint; writes diffusion.json, diffusion.md and diffusion.png to --out DIR",
    )
    diffusion.add_argument("--diffusion", default=None, metavar="DIR", help="diffusion checkpoint folder to evaluate")
    diffusion.add_argument(
        "--n-generate", type=int, default=16, metavar="N", help="generated shapes per category (default 16)"
    )
    diffusion.add_argument(
        "--resolution", type=int, default=64, metavar="R", help="meshing grid of every decode (default 64)"
    )
    diffusion.add_argument(
        "--generation-tries",
        type=int,
        default=None,
        metavar="N",
        help="draws per generated shape at most, with splice generate's well-formedness check "
        "(default: splice generate's, 4; 1: the model's first draws, no check)",
    )
    diffusion.add_argument("--seed", type=int, default=0, help="seeds every measurement (default 0)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


def _eval_arguments(argv: list[str]) -> list[str]:
    """The arguments after the ``eval`` command word (global options come before it)."""
    return argv[argv.index("eval") + 1 :] if "eval" in argv else argv[1:]


def run_report(args: argparse.Namespace) -> int:
    """``splice eval --report DIR``: write the markdown report; returns the exit code."""
    import shlex

    import attrs

    from splice_apps.evaluation.report import ReportConfig, quick_config, write_report
    from splice_core.errors import SpliceError
    from splice_neural.data import RecordDataset
    from splice_neural.decoding import load_model, make_backend
    from splice_neural.figures import require_figures

    require_figures("splice eval --report")
    cfg = (
        quick_config()
        if args.quick
        else ReportConfig(real_per_category=args.real, procedural_per_category=args.procedural_per_category)
    )
    cfg = attrs.evolve(cfg, truth=args.truth)
    if args.fit:
        if not args.fit > 0 or not math.isfinite(args.fit):
            print(f"error: --fit expects a number of seconds > 0, got {args.fit}")
            return 2
        cfg = attrs.evolve(cfg, fit_seconds=float(args.fit))
    checkpoints = {"default" if args.checkpoint is None else str(args.checkpoint): args.checkpoint}
    for spec in args.ablation:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            print(f"error: --ablation expects NAME=CHECKPOINT, got {spec!r}")
            return 2
        checkpoints[name] = path
    bf16 = bf16_wanted(args)
    try:
        backends = {
            name: make_backend("eager", model=load_model(path), device="cpu", autocast_bf16=bf16)
            for name, path in checkpoints.items()
        }
        main = dict([next(iter(backends.items()))])
        ablations = {name: b for name, b in backends.items() if name not in main}
        dataset = RecordDataset(args.data, split="test")
        path = write_report(
            args.report,
            dataset,
            main,
            cfg,
            ablations,
            command="splice eval " + " ".join(shlex.quote(a) for a in _eval_arguments(sys.argv)),
            progress=lambda line: print(line, file=sys.stderr, flush=True),
            ablation_notes=args.ablation_notes,
        )
    except (SpliceError, ValueError, OSError) as exc:
        print(f"error: {exc}")
        return 1
    print(f"report: {path} ({attrs.asdict(cfg)})")
    return 0


def rotation_report(model: Any, dataset: Any, args: argparse.Namespace, bf16: bool) -> dict[str, Any]:
    """The rotation check (:mod:`splice_neural.rotation_check`) on the evaluated shapes,
    grouped like the fidelity rows: per group the median error per angle, and every row."""
    from splice_neural.decoding import make_backend
    from splice_neural.encoding import encode_record
    from splice_neural.fidelity import largest_part
    from splice_neural.rotation_check import rotation_errors
    from splice_neural.rotation_check import summarize as summarize_rotation

    backend = make_backend("eager", model=model, device="cpu", autocast_bf16=bf16)
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for index in evaluation_order(dataset.entries, args.procedural):
        record = dataset[index]
        group = "procedural" if is_procedural(record.source) else f"real/{record.category}"
        row = rotation_errors(
            backend, encode_record(model, record), largest_part(record), resolution=args.rotation_resolution
        )
        groups[group].append({"source": record.source, **row})
        print(f"rotation {group} {record.source}: {row['errors']}", file=sys.stderr, flush=True)
    return {group: {"median_error_degrees": summarize_rotation(rows), "rows": rows} for group, rows in groups.items()}


def run(args: argparse.Namespace) -> int:
    """Evaluate and print the JSON report; returns the exit code."""
    import torch

    if getattr(args, "report", None):
        return run_report(args)
    if getattr(args, "diffusion", None):
        from splice_apps.evaluation.diffusion_eval import run_from_args

        return run_from_args(args)

    from splice_core.atomic import write_text_atomic
    from splice_neural.data import RecordDataset
    from splice_neural.decoding import load_model

    torch.manual_seed(0)
    model = load_model(args.checkpoint)
    bf16 = bf16_wanted(args)
    dataset = RecordDataset(args.data, split="test")
    groups: dict[str, list[dict[str, float]]] = defaultdict(list)
    start = time.perf_counter()
    for index in evaluation_order(dataset.entries, args.procedural):
        record = dataset[index]
        source = record.source
        group = "procedural" if is_procedural(source) else f"real/{record.category}"
        row = evaluate_record(model, record, bf16=bf16, grid_sample=args.grid_sample, truth=args.truth)
        groups[group].append(row)
        print(f"{group} {source}: {groups[group][-1]}", file=sys.stderr, flush=True)
    report = {group: summarize(rows) for group, rows in sorted(groups.items())}
    if args.rotation:
        report["rotation"] = rotation_report(model, dataset, args, bf16=bf16)
    report["seconds"] = round(time.perf_counter() - start, 1)
    report["resolution"] = RESOLUTION
    report["grid_sample"] = args.grid_sample
    report["truth"] = args.truth
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        write_text_atomic(args.out, text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
