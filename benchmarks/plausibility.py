"""The refine plausibility probe's residuals, printed as one JSON object: where
``PLAUSIBLE_RESIDUAL`` comes from and what it re-draws.

Per-part residuals (``splice_neural.diffusion.plausibility.part_residuals``, seed ``k``
for shape ``k``, as the evaluation refines) of the real training shapes (the threshold's
source: a quantile of them), the real test shapes unedited, and the paper's extreme edit
of the first 8 test shapes; and the share of each group's parts above each threshold.

    python benchmarks/plausibility.py --data CACHE --encoded ENCODED.npz [--diffusion DIR]

``CACHE`` is a prepared dataset (its real test shapes are encoded with the default
checkpoint); ``ENCODED.npz`` the shape-set file the diffusion model trains on
(``splice data encode``), of which the real (non-procedural) training shapes are used.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from splice_apps.evaluation.diffusion_eval import stretch_edit
from splice_apps.evaluation.diffusion_setup import fits, load_real_shapes
from splice_neural.data.sources import is_procedural
from splice_neural.decoding import load_model
from splice_neural.diffusion import load_diffusion, load_shape_set
from splice_neural.diffusion.plausibility import part_residuals
from splice_neural.diffusion_defaults import PLAUSIBLE_RESIDUAL

QUANTILES = (0.5, 0.9, 0.95, 0.99, 0.995)


def residuals_of(model, shapes) -> np.ndarray:
    """All valid parts' residuals of ``shapes`` (shape ``k`` probed with seed ``k``)."""
    return np.concatenate([part_residuals(model, shape, seed=k) for k, shape in enumerate(shapes)] or [np.zeros(0)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="prepared dataset folder (real test shapes)")
    parser.add_argument("--encoded", required=True, help="shape-set file of the training codes (splice data encode)")
    parser.add_argument("--diffusion", default=None, help="diffusion checkpoint folder (default: bundled)")
    parser.add_argument("--extreme", type=int, default=8, help="test shapes given the extreme edit")
    args = parser.parse_args()

    model = load_diffusion() if args.diffusion is None else load_diffusion(args.diffusion)
    train = [
        s
        for s in load_shape_set(args.encoded)
        if fits(model, s) and not is_procedural(str(s.metadata.get("source", "procedural")))
    ]
    test = [s.shape for s in load_real_shapes(args.data, "test", load_model(None)) if fits(model, s.shape)]
    groups = {
        "train": residuals_of(model, train),
        "test_unedited": residuals_of(model, test),
        "test_extreme_edit": residuals_of(model, [stretch_edit(s) for s in test[: args.extreme]]),
    }
    thresholds = sorted({PLAUSIBLE_RESIDUAL, *(float(np.quantile(groups["train"], q)) for q in (0.95, 0.99))})
    report = {
        "shapes": {"train": len(train), "test": len(test), "extreme": min(args.extreme, len(test))},
        "parts": {name: int(len(values)) for name, values in groups.items()},
        "train_quantiles": {str(q): float(np.quantile(groups["train"], q)) for q in QUANTILES},
        "shipped_threshold": PLAUSIBLE_RESIDUAL,
        "redrawn_share": {
            f"{threshold:.5f}": {name: float(np.mean(values > threshold)) for name, values in groups.items()}
            for threshold in thresholds
        },
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
