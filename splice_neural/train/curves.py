"""Plot a run's ``metrics.jsonl`` (training losses, validation IoU and ghost) to a PNG.

``python -m splice_neural.train.curves runs/default/metrics.jsonl docs/training/curves.png``
(needs matplotlib, part of the ``dev`` extra).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def read_metrics(path: str | Path) -> tuple[list[dict], list[dict]]:
    """(train rows, validation rows) of a metrics log."""
    rows = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    return [r for r in rows if r.get("kind") == "train"], [r for r in rows if r.get("kind") == "val"]


def plot_curves(metrics: str | Path, out: str | Path) -> Path:
    """Write a two-panel figure: losses against minutes, validation metrics against minutes."""
    from splice_neural.figures import new_figure

    train, val = read_metrics(metrics)
    fig = new_figure("the training-curves figure", figsize=(11, 4))
    left, right = fig.subplots(1, 2)
    minutes = [r["elapsed_s"] / 60 for r in train]
    for key in ("occupancy", "attention", "total"):
        values = [r[key] for r in train if key in r]
        # the total holds the pose NLL, negative once the poses fit: no place on a log axis
        if len(values) == len(train) and min(values, default=0.0) > 0:
            left.plot(minutes, values, label=key)
    left.set_yscale("log")
    left.set_xlabel("minutes")
    left.set_title("training losses")
    left.legend()
    vmin = [r["elapsed_s"] / 60 for r in val]
    for key in ("iou", "edit_iou", "ghost", "surface_iou", "surface_ghost"):
        rows = [(m, r[key]) for m, r in zip(vmin, val, strict=True) if key in r]
        if rows:
            style = "--" if key.startswith("surface") else "-"
            right.plot(*zip(*rows, strict=True), style, marker="o", label=key.replace("_", " "))
    right.set_ylim(0, 1)
    right.set_xlabel("minutes")
    right.set_title("validation (held-out shapes, 64³; dashed: surface truth)")
    right.legend()
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


if __name__ == "__main__":
    print(plot_curves(sys.argv[1], sys.argv[2]))
