"""Is the network's gap on unseen shapes capacity or generalisation? Train vs test split (JSON).

For the same number of records of every group (real chair / table / airplane and
procedural) from each split: the fidelity protocol's IoU, edit IoU and ghost against
both truths, beside the **ceiling** of the voxel truth (the IoU a decoder of the exact
surface would score against it; :mod:`benchmarks.truth_floor`). A network limited by
capacity scores low on both splits; one limited by its data scores near the ceiling
on the shapes it trained on and low on the others.

    python benchmarks/generalisation.py --data CACHE_SDF [--per-group 6] [--checkpoint DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict

import numpy as np
import torch


def group_of(key: str) -> str:
    """``real/chair/partnet_1`` -> ``real/chair``; every procedural record -> ``procedural``."""
    parts = key.split("/")
    return "procedural" if parts[0] == "procedural" else "/".join(parts[:2])


def spread(indices: list[int], count: int) -> list[int]:
    """``count`` indices spread evenly over ``indices`` (all of them if there are fewer)."""
    if len(indices) <= count:
        return indices
    picks = np.linspace(0, len(indices) - 1, count).round().astype(int)
    return [indices[i] for i in picks]


def main() -> None:
    from truth_floor import voxel_ceiling  # beside this script

    from splice_backends.hardware import cpu_description
    from splice_neural.data import RecordDataset
    from splice_neural.decoding import load_model
    from splice_neural.train.validate import evaluate_record

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="a cache prepared with --distance-grids")
    parser.add_argument("--per-group", type=int, default=6, help="records per group and split")
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the shipped one)")
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = load_model(args.checkpoint).eval()
    started = time.perf_counter()
    rows: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for split in ("train", "test"):
        dataset = RecordDataset(args.data, split=split)
        by_group: dict[str, list[int]] = defaultdict(list)
        for index, entry in enumerate(dataset.entries):
            by_group[group_of(str(entry["key"]))].append(index)
        for group, indices in sorted(by_group.items()):
            for index in spread(indices, args.per_group):
                record = dataset[index]
                if record.distance_grids is None:
                    raise SystemExit(
                        f"{dataset.entries[index]['key']}: no distance grids (prepare with --distance-grids)"
                    )
                scores = evaluate_record(model, record, args.resolution, bf16=True, truths=("voxels", "surface"))
                scores["voxel_ceiling"] = voxel_ceiling(record)[0]
                for name, value in scores.items():
                    rows[f"{group}/{split}"][name].append(float(value))
            print(f"{split} {group}: {len(rows[f'{group}/{split}']['iou'])} records", file=sys.stderr, flush=True)
    report = {
        name: {key: round(float(np.nanmean(values)), 3) for key, values in columns.items()}
        | {"records": len(columns["iou"])}
        for name, columns in sorted(rows.items())
    }
    for columns in report.values():
        columns["iou_over_ceiling"] = round(columns["iou"] / columns["voxel_ceiling"], 3)
    print(
        json.dumps(
            {
                "checkpoint": args.checkpoint or "shipped",
                "resolution": args.resolution,
                "cpu": cpu_description(),
                "seconds": round(time.perf_counter() - started, 1),
                "groups": report,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
