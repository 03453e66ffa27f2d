"""The A/B table of training runs: validation, rotation check and speed, one row per run.

For each run directory (``splice train --out DIR``) it reads the last validation row
and the training speed from ``metrics.jsonl``, then runs the rotation check
(:mod:`splice_neural.rotation_check`) with the run's checkpoint on the first N test
records of a data cache (their largest part turned 30/60/90° about x, y, z). Prints
JSON and a markdown table (``--markdown FILE`` also writes the table).

    python benchmarks/ab_table.py --data CACHE RUN_DIR [RUN_DIR ...] [--shapes 6] [--resolution 32]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from splice_neural.data import RecordDataset
from splice_neural.decoding import load_model, make_backend
from splice_neural.encoding import encode_record
from splice_neural.fidelity import largest_part
from splice_neural.rotation_check import rotation_errors, summarize


def read_metrics(run: Path) -> dict:
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines() if line.strip()]
    train = [r for r in rows if r.get("kind") == "train"]
    val = [r for r in rows if r.get("kind") == "val"]
    last = val[-1] if val else {}
    minutes = train[-1]["elapsed_s"] / 60 if train else float("nan")
    return {
        "steps": train[-1]["step"] if train else 0,
        "minutes": round(minutes, 1),
        "steps_per_minute": round(train[-1]["step"] / minutes, 1) if train else float("nan"),
        "train_accuracy_last": round(float(np.mean([r["accuracy"] for r in train[-5:]])), 3) if train else None,
        "val_iou": last.get("iou"),
        "val_edit_iou": last.get("edit_iou"),
        "val_ghost": last.get("ghost"),
    }


def rotation_row(run: Path, dataset: RecordDataset, shapes: int, resolution: int) -> dict:
    model = load_model(run / "checkpoint")
    backend = make_backend("eager", model=model, device="cpu", autocast_bf16=True)
    real = [i for i, e in enumerate(dataset.entries) if not str(e["source"]).startswith("procedural")]
    rows = []
    for index in real[:shapes]:
        record = dataset[index]
        rows.append(rotation_errors(backend, encode_record(model, record), largest_part(record), resolution=resolution))
    return summarize(rows)


def revalidate(run: Path, dataset: RecordDataset, shapes: int, grid_sample: int) -> dict:
    """IoU, edit IoU and ghost of the run's checkpoint by today's protocol (:mod:`splice_neural.fidelity`),
    on the first ``shapes`` test records, so runs made by different code versions compare."""
    from splice_neural.fidelity import evaluate_record

    model = load_model(run / "checkpoint")
    rows = [
        evaluate_record(model, dataset[i], 64, edits=("move",), bf16=True, grid_sample=grid_sample)
        for i in range(min(shapes, len(dataset)))
    ]
    return {
        "iou": round(float(np.mean([r["iou"] for r in rows])), 4),
        "edit_iou": round(float(np.mean([r["move"] for r in rows])), 4),
        "ghost": round(float(np.nanmean([r["ghost"] for r in rows])), 4),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--data", required=True, help="data cache whose test split the rotation check uses")
    parser.add_argument("--shapes", type=int, default=6, help="real test shapes for the rotation check")
    parser.add_argument("--resolution", type=int, default=32, help="grid of the rotation check")
    parser.add_argument("--markdown", type=Path, default=None, help="also write the table here")
    parser.add_argument(
        "--revalidate",
        type=int,
        default=8,
        metavar="N",
        help="re-measure IoU / edit IoU / ghost on N test records by today's protocol (0: off)",
    )
    parser.add_argument("--grid-sample", type=int, default=60000, help="64³ grid points per re-measurement")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    dataset = RecordDataset(args.data, split="test")
    table = {}
    for run in args.runs:
        table[run.name] = {
            **read_metrics(run),
            "rotation_error": rotation_row(run, dataset, args.shapes, args.resolution),
        }
        if args.revalidate:
            table[run.name]["now"] = revalidate(run, dataset, args.revalidate, args.grid_sample)
        print(f"{run.name}: {table[run.name]}", file=sys.stderr, flush=True)
    lines = [
        "| run | steps | steps/min | train acc | IoU | edit IoU | ghost | rot. err 30° | 60° | 90° |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in table.items():
        rot = row["rotation_error"]
        now = row.get("now") or {"iou": row["val_iou"], "edit_iou": row["val_edit_iou"], "ghost": row["val_ghost"]}
        cells = [
            row["steps"],
            row["steps_per_minute"],
            row["train_accuracy_last"],
            now["iou"],
            now["edit_iou"],
            now["ghost"],
            rot["30"],
            rot["60"],
            rot["90"],
        ]
        text = [
            f"{c:.3f}" if isinstance(c, float) and c < 10 else (f"{c:.1f}" if isinstance(c, float) else str(c))
            for c in cells
        ]
        lines.append(f"| {name} | " + " | ".join(text) + " |")
    markdown = "\n".join(lines) + "\n"
    if args.markdown:
        args.markdown.write_text(markdown)
    print(json.dumps({"runs": table, "seconds": round(time.perf_counter() - start, 1)}, indent=2))
    print(markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
