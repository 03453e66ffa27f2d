"""Diffusion A/B on token statistics (no decoding): train one config, then measure it.

Refine (t=10 and t=100; eta 1, and eta 0 at t=100) of the first 12 encoded real test
shapes: mean |log radius error|, centre shift (shape units) and relative change of
``z``; 32 random generations: valid part counts, the share with >= 4 parts and the
median radius, beside the training codes' median radius. Prints one JSON line.

    splice data encode CACHE --out train_codes.npz
    splice data encode CACHE --split test --out test_codes.npz
    python benchmarks/diffusion_ab.py NAME --minutes 4 --train train_codes.npz --test test_codes.npz \
        --config '{"prediction": "v"}' [--train-config '{"padding_weight": 0.1}'] [--runs DIR]

The December table (``docs/training/diffusion_ab_december.md``) came from 4-minute runs
on one thread each, beside the autoencoder's training run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from splice_core.shape import PartShape
from splice_neural.diffusion import DiffusionConfig, generate_shapes, load_diffusion, refine_shape
from splice_neural.diffusion.config import DiffusionTrainConfig
from splice_neural.diffusion.shape_set import load_shape_set
from splice_neural.diffusion.train import train_diffusion


def radius_stats(shapes: list[PartShape]) -> tuple[float, float]:
    """Median radius of all valid parts and the share of parts whose largest radius is < 0.02."""
    radii = np.concatenate([np.stack([p.g.radii for p in s.parts if p.valid]) for s in shapes if s.n_valid])
    return float(np.median(radii)), float((radii.max(axis=1) < 0.02).mean())


def refine_changes(model, shapes: list[PartShape], t: int, eta: float) -> dict[str, float]:
    """Mean change per part when each unedited shape is refined at ``t``."""
    log_radii, shifts, codes = [], [], []
    for seed, shape in enumerate(shapes):
        refined = refine_shape(model, shape, t=t, seed=seed, eta=eta)
        for before, after in zip(shape.parts, refined.parts, strict=True):
            log_radii.append(np.abs(np.log(after.g.radii / before.g.radii)).mean())
            shifts.append(np.linalg.norm(after.g.center - before.g.center))
            codes.append(np.linalg.norm(after.z - before.z) / np.linalg.norm(before.z))
    return {
        "log_radii_err": float(np.mean(log_radii)),
        "center_shift": float(np.mean(shifts)),
        "z_rel": float(np.mean(codes)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name")
    parser.add_argument("--minutes", type=float, default=4.0, help="training budget (0: measure an existing run)")
    parser.add_argument("--train", type=Path, required=True, help="encoded training shapes (shape-set file)")
    parser.add_argument("--test", type=Path, required=True, help="encoded test shapes (shape-set file)")
    parser.add_argument("--config", default="{}", help="DiffusionConfig fields (JSON)")
    parser.add_argument("--train-config", default="{}", help="DiffusionTrainConfig fields (JSON)")
    parser.add_argument("--runs", type=Path, default=Path("runs/diffusion_ab"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    train = load_shape_set(args.train)
    test = [s for s in load_shape_set(args.test) if s.n_valid <= 24 and s.metadata.get("source") != "procedural"][:12]
    out = args.runs / args.name
    if args.minutes > 0:
        config = DiffusionConfig(**json.loads(args.config))
        train_config = DiffusionTrainConfig(**json.loads(args.train_config))
        train_diffusion(train, config, out, minutes=args.minutes, train_config=train_config, progress=False)
    model = load_diffusion(out)
    median, small = radius_stats(train)
    result = {"name": args.name, "train_radius_median": median, "train_small_frac": small}
    for t, eta in ((10, 1.0), (100, 1.0), (100, 0.0)):
        result[f"refine{t}_eta{eta:g}"] = refine_changes(model, test, t, eta)
    generated = generate_shapes(model, n=32, seed=0, steps=100)
    counts = [g.n_valid for g in generated]
    median, small = radius_stats(generated)
    result["generate"] = {
        "parts": counts,
        "frac_ge4": float(np.mean([c >= 4 for c in counts])),
        "radius_median": median,
        "small_frac": small,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
