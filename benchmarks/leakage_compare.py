"""Per-shape leakage of the report's move and delete on the real test split, for two or more checkpoints (JSON).

The report gives one mean per op; a mean of ratios is easily carried by one shape whose
untouched parts decode small. This prints every shape's leakage beside the mean and
median, checkpoint by checkpoint (same protocol as ``splice eval --report``).

    python benchmarks/leakage_compare.py --data CACHE --checkpoints OLD_DIR NEW_DIR
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

OPS = ("move", "delete")


def main() -> None:
    from splice_apps.evaluation.report import ReportConfig, decode, edit_row
    from splice_core.plugins import PluginRegistry
    from splice_neural.data import RecordDataset
    from splice_neural.decoding import load_model, make_backend
    from splice_neural.encoding import encode_record

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True)
    parser.add_argument(
        "--checkpoints", nargs="+", required=True, help="checkpoint folders ('bundled': the shipped one)"
    )
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    dataset = RecordDataset(args.data, split="test")
    real = [i for i, e in enumerate(dataset.entries) if str(e["key"]).startswith("real/")]
    config = ReportConfig()
    report: dict[str, dict] = {}
    for checkpoint in args.checkpoints:
        model = load_model(None if checkpoint == "bundled" else checkpoint)
        backend = make_backend("eager", model=model, device="cpu", autocast_bf16=True)
        registry = PluginRegistry()
        rows = {}
        for index in real:
            record = dataset[index]
            shape = encode_record(model, record)
            before = decode(backend, shape, config.resolution)
            rows[str(dataset.entries[index]["key"])] = {
                op: round(edit_row(backend, shape, record, op, config, before, None, registry)["leakage"], 4)
                for op in OPS
            }
        summary = {
            op: {
                "mean": round(float(np.nanmean([r[op] for r in rows.values()])), 4),
                "median": round(float(np.nanmedian([r[op] for r in rows.values()])), 4),
            }
            for op in OPS
        }
        report[checkpoint] = {"summary": summary, "shapes": rows}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
