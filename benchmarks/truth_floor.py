"""How far apart the fidelity protocol's two ground truths are, per group of a data cache (JSON).

For every record with signed distance grids: the IoU between the ``voxels`` truth (the
nearest occupancy cell) and the ``surface`` truth (sign of the distance grids) at the
occupancy grid's cell centres, and the surface truth's volume over the voxel truth's.
A decoder that drew the exact surface would score this IoU against the voxel truth.

    python benchmarks/truth_floor.py --data CACHE [--splits test train]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np


def voxel_ceiling(record) -> tuple[float, float]:
    """(IoU of the surface truth against the voxel truth, surface volume / voxel volume) on
    the record's occupancy grid: what a decoder of the exact surface scores under the voxel truth."""
    voxels = record.occupancy_grids.any(axis=0)
    surface = (record.distance_grids.astype(np.float32) < 0).any(axis=0)
    return float((voxels & surface).sum() / max((voxels | surface).sum(), 1)), float(
        surface.sum() / max(voxels.sum(), 1)
    )


def main() -> None:
    from splice_neural.data import RecordDataset

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="a cache prepared with --distance-grids")
    parser.add_argument("--splits", nargs="+", default=["test", "train"])
    args = parser.parse_args()
    groups: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for split in args.splits:
        dataset = RecordDataset(args.data, split=split)
        for index, entry in enumerate(dataset.entries):
            record = dataset[index]
            if record.distance_grids is None:
                continue
            ceiling, volume_ratio = voxel_ceiling(record)
            group = groups[f"{split}/" + "/".join(str(entry["key"]).split("/")[:2])]
            group["iou"].append(ceiling)
            group["volume_ratio"].append(volume_ratio)
    report = {
        name: {
            "shapes": len(values["iou"]),
            "iou_mean": round(float(np.mean(values["iou"])), 3),
            "iou_min": round(float(np.min(values["iou"])), 3),
            "surface_over_voxel_volume": round(float(np.mean(values["volume_ratio"])), 3),
        }
        for name, values in sorted(groups.items())
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
