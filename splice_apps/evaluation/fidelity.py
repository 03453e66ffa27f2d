"""Reconstruction and editing fidelity of a checkpoint, at 64³, printed as JSON.

For each held-out record (the real test split per category, and procedural test shapes):

* ``iou``: volumetric IoU of the decoded shape against the record's ground truth;
* ``move`` / ``rotate`` / ``scale``: the part with most voxels is moved 0.15 along x
  (towards the shape's centre line), rotated 30° about y around its centroid, or scaled
  ×1.3 about its centroid; IoU of the decoded edit against the exact edited ground truth
  ``OR_i occ_i(T_i⁻¹ x)``;
* ``ghost``: after the move, the fraction of the part's vacated volume (not covered by
  the edited ground truth) still decoded as occupied.

Usage: ``splice eval --data cache/data [--checkpoint DIR] [--procedural 40]`` (or
``python benchmarks/reconstruction.py`` with the same arguments).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict

import numpy as np

from splice_neural.data.sources import is_procedural

RESOLUTION = 64


def edits(record) -> tuple[int, dict[str, np.ndarray]]:
    """The largest part and (P, 4, 4) transforms for each test edit."""
    from splice_neural.train.augment import similarity_matrix

    sizes = np.asarray(record.part_voxels).reshape(len(record.part_centroids), -1).sum(axis=1)
    part = int(np.argmax(sizes))
    centre = np.asarray(record.part_centroids[part], dtype=np.float64)
    identity = np.tile(np.eye(4), (len(sizes), 1, 1))
    angle = np.deg2rad(30.0)
    rot_y = np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]])
    direction = -1.0 if centre[0] > 0 else 1.0
    out = {}
    for name, matrix in (
        ("move", similarity_matrix(1.0, np.eye(3), np.array([direction * 0.15, 0, 0]))),
        ("rotate", similarity_matrix(1.0, rot_y, np.zeros(3), pivot=centre)),
        ("scale", similarity_matrix(1.3, np.eye(3), np.zeros(3), pivot=centre)),
    ):
        transforms = identity.copy()
        transforms[part] = matrix
        out[name] = transforms
    return part, out


def evaluate_record(model, record, bf16: bool, grid_sample: int | None = None, seed: int = 0) -> dict[str, float]:
    """IoU of the reconstruction and of each edit, and the ghost fraction after the move.

    With ``grid_sample`` the metrics are computed on that many grid points drawn
    uniformly (seeded) from the 64³ grid: an unbiased estimate of the full-grid values
    at a fraction of the decoding cost.
    """
    from splice_neural.metrics.iou import ghost_fraction, grid_points, iou
    from splice_neural.train.targets import part_occupancy, record_bounds
    from splice_neural.train.validate import decode_record

    bounds = record_bounds(record)
    points = grid_points(bounds, RESOLUTION)
    shape3: tuple[int, ...] = (RESOLUTION,) * 3
    if grid_sample is not None and grid_sample < len(points):
        points = points[np.random.default_rng(seed).choice(len(points), grid_sample, replace=False)]
        shape3 = (grid_sample,)
    grids = np.asarray(record.occupancy_grids)
    truth_parts = part_occupancy(grids, bounds, points)
    truth = truth_parts.any(axis=0).reshape(shape3)
    row = {"iou": iou((decode_record(model, record, points, bf16=bf16) > 0).reshape(shape3), truth)}
    part, transforms = edits(record)
    for name, t in transforms.items():
        edited_truth = part_occupancy(grids, bounds, points, t).any(axis=0).reshape(shape3)
        decoded = (decode_record(model, record, points, t, bf16=bf16) > 0).reshape(shape3)
        row[name] = iou(decoded, edited_truth)
        if name == "move":
            row["ghost"] = ghost_fraction(decoded, truth_parts[part].reshape(shape3), edited_truth)
    return row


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
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: bundled)")
    parser.add_argument("--procedural", type=int, default=40,
                        help="procedural test shapes to evaluate, spread over the categories")
    parser.add_argument("--fp32", action="store_true", help="decode in fp32 instead of bf16 autocast")
    parser.add_argument("--out", default=None, help="also write the JSON report to this file")
    parser.add_argument(
        "--grid-sample", type=int, default=None, metavar="N",
        help="estimate the 64³ metrics on N random grid points per shape (default: the full grid)",
    )
    report = parser.add_argument_group(
        "report", "with --report: the full markdown report (reconstruction CD/EMD/ACC with floors, editing "
        "fidelity of every op, sequential robustness, ablations, qualitative figure)"
    )
    report.add_argument("--report", default=None, metavar="DIR", help="write report.md, results.json and PNGs here")
    report.add_argument("--ablation", action="append", default=[], metavar="NAME=CHECKPOINT",
                        help="also evaluate this checkpoint as an ablation row (repeatable)")
    report.add_argument("--ablation-notes", default="", help="text placed under the ablation table")
    report.add_argument("--real", type=int, default=None, metavar="N",
                        help="real test shapes per category (default all)")
    report.add_argument("--procedural-per-category", type=int, default=3, metavar="N",
                        help="procedural test shapes per category in the report (default 3)")
    report.add_argument("--quick", action="store_true", help="tiny grids and one shape per group (a smoke test)")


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

    cfg = quick_config() if args.quick else ReportConfig(
        real_per_category=args.real, procedural_per_category=args.procedural_per_category
    )
    checkpoints = {"default" if args.checkpoint is None else str(args.checkpoint): args.checkpoint}
    for spec in args.ablation:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            print(f"error: --ablation expects NAME=CHECKPOINT, got {spec!r}")
            return 2
        checkpoints[name] = path
    try:
        backends = {
            name: make_backend("eager", model=load_model(path), device="cpu", autocast_bf16=not args.fp32)
            for name, path in checkpoints.items()
        }
        main = dict([next(iter(backends.items()))])
        ablations = {name: b for name, b in backends.items() if name not in main}
        dataset = RecordDataset(args.data, split="test")
        path = write_report(
            args.report, dataset, main, cfg, ablations,
            command="splice eval " + " ".join(shlex.quote(a) for a in _eval_arguments(sys.argv)),
            progress=lambda line: print(line, file=sys.stderr, flush=True),
            ablation_notes=args.ablation_notes,
        )
    except (SpliceError, ValueError, OSError) as exc:
        print(f"error: {exc}")
        return 1
    print(f"report: {path} ({attrs.asdict(cfg)})")
    return 0


def run(args: argparse.Namespace) -> int:
    """Evaluate and print the JSON report; returns the exit code."""
    import torch

    if getattr(args, "report", None):
        return run_report(args)

    from splice_core.atomic import write_text_atomic
    from splice_neural.data import RecordDataset
    from splice_neural.decoding import load_model

    torch.manual_seed(0)
    model = load_model(args.checkpoint)
    dataset = RecordDataset(args.data, split="test")
    groups: dict[str, list[dict[str, float]]] = defaultdict(list)
    start = time.perf_counter()
    for index in evaluation_order(dataset.entries, args.procedural):
        record = dataset[index]
        source = record.source
        group = "procedural" if is_procedural(source) else f"real/{record.category}"
        groups[group].append(evaluate_record(model, record, bf16=not args.fp32, grid_sample=args.grid_sample))
        print(f"{group} {source}: {groups[group][-1]}", file=sys.stderr, flush=True)
    report = {group: summarize(rows) for group, rows in sorted(groups.items())}
    report["seconds"] = round(time.perf_counter() - start, 1)
    report["resolution"] = RESOLUTION
    report["grid_sample"] = args.grid_sample
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        write_text_atomic(args.out, text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
