"""How close a distilled decoder stays to its teacher, and how much faster it decodes.

For each test record (real shapes first): the reconstruction and the protocol's three
edits (:mod:`splice_neural.fidelity`: move, rotate, scale of the largest part) decoded
by both networks on the record's ``resolution``³ grid (or ``--grid-sample`` points of
it). Per case: the share of points where the two agree on the sign, the IoU of the
student's occupied set against the teacher's, and each network's IoU against the
ground truth. Speed: points per second of each decoder on the record's own parts,
interleaved (teacher, student, teacher, ...) in one run, fp32.

    python benchmarks/distilled_decoder.py --data CACHE --student fast --shapes 12

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import torch

from splice_neural.data import RecordDataset
from splice_neural.decoding import load_model
from splice_neural.fidelity import decode_record, edit_transforms, part_truth, record_tensors
from splice_neural.metrics.iou import grid_points, iou
from splice_neural.train.targets import record_bounds

CASES = ("reconstruction", "move", "rotate", "scale")


def agreement_rows(teacher, student, record, resolution: int, grid_sample: int | None, truth: str) -> list[dict]:
    points = grid_points(record_bounds(record), resolution)
    if grid_sample is not None and grid_sample < len(points):
        points = points[np.random.default_rng(0).choice(len(points), grid_sample, replace=False)]
    _, transforms = edit_transforms(record)
    rows = []
    for case in CASES:
        t = transforms.get(case)
        target = part_truth(record, points, t, truth).any(axis=0)
        a = decode_record(teacher, record, points, t) > 0
        b = decode_record(student, record, points, t) > 0
        rows.append(
            {
                "case": case,
                "sign_agreement": round(float((a == b).mean()), 5),
                "iou_student_vs_teacher": round(iou(b, a), 4),
                "teacher_iou": round(iou(a, target), 4),
                "student_iou": round(iou(b, target), 4),
            }
        )
    return rows


@torch.inference_mode()
def throughput(models: dict, record, points: int, repeats: int) -> dict[str, int]:
    """Points per second of each model's decoder on ``record``'s parts (best of ``repeats``)."""
    voxels, centroids, valid = record_tensors(record, torch.device("cpu"))
    query = torch.rand(1, points, 3) - 0.5
    embedded = {}
    for name, model in models.items():
        z, g = model.encode(voxels, centroids, valid)
        embedded[name] = model.embed(z, g, valid)
        model.decode(embedded[name], valid, query)  # warm
    best = {name: 0.0 for name in models}
    for _ in range(repeats):
        for name, model in models.items():
            start = time.perf_counter()
            model.decode(embedded[name], valid, query)
            best[name] = max(best[name], points / (time.perf_counter() - start))
    return {name: round(value) for name, value in best.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="prepared cache (its test split is used)")
    parser.add_argument("--teacher", default="default")
    parser.add_argument("--student", default="fast")
    parser.add_argument("--shapes", type=int, default=12)
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--grid-sample", type=int, default=None)
    parser.add_argument("--truth", choices=("voxels", "surface"), default="surface")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    teacher, student = load_model(args.teacher), load_model(args.student)
    dataset = RecordDataset(args.data, split="test")
    order = sorted(range(len(dataset.entries)), key=lambda i: "procedural" in str(dataset.entries[i].get("source")))
    records = [dataset[i] for i in order[: args.shapes]]
    shapes = []
    for record in records:
        rows = agreement_rows(teacher, student, record, args.resolution, args.grid_sample, args.truth)
        shapes.append({"source": str(record.source), "parts": len(record.part_centroids), "rows": rows})
    means = {
        case: {
            key: round(float(np.mean([s["rows"][k][key] for s in shapes])), 4)
            for key in ("sign_agreement", "iou_student_vs_teacher", "teacher_iou", "student_iou")
        }
        for k, case in enumerate(CASES)
    }
    most_parts = max(records, key=lambda r: len(r.part_centroids))
    fewest_parts = min(records, key=lambda r: len(r.part_centroids))
    speed = {
        f"{len(r.part_centroids)}_parts": throughput({"teacher": teacher, "student": student}, r, 16384, 4)
        for r in (fewest_parts, most_parts)
    }
    report = {
        "teacher": args.teacher,
        "student": args.student,
        "student_config": {k: getattr(student.config, k) for k in ("width", "heads", "cross_attention_layers")},
        "cpu": platform.processor() or platform.machine(),
        "threads": args.threads,
        "resolution": args.resolution,
        "grid_sample": args.grid_sample,
        "truth": args.truth,
        "mean": means,
        "points_per_second_fp32": speed,
        "shapes": shapes,
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
