"""Mixing the part-frame features by multiply-adds against torch's batched product (one JSON object).

The first attention block mixes each point's local features over its kept parts,
``mixed[n, h] = Σ_k w[n, h, k] · local[n, k]``, weights (N, H, K) and features (N, K, F).
As a batched product that is N tiny (H, K) × (K, F) matrices; as multiply-adds, one
broadcast pass per kept part. This times both for each K (the decoder's shapes: 8192
points, 4 heads, 33 features; median of ``--repeats``), which is where
:data:`splice_neural.model.attention.MIX_LOOP_PARTS` comes from.

    python benchmarks/local_mixing.py [--points 8192] [--repeats 30]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from splice_backends.hardware import cpu_description
from splice_neural.model.attention import MIX_LOOP_PARTS, mix_by_multiply_adds

HEADS, FEATURES = 4, 33


def batched(weights: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
    return torch.matmul(weights, local)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=8192)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--parts", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6, 8, 11, 19])
    args = parser.parse_args()
    generator = torch.Generator().manual_seed(0)
    rows = []
    with torch.inference_mode():
        for kept in args.parts:
            weights = torch.rand(1, args.points, HEADS, kept, generator=generator)
            local = torch.rand(1, args.points, kept, FEATURES, generator=generator)
            variants = {"batched_product": batched, "multiply_adds": mix_by_multiply_adds}
            seconds = {name: [] for name in variants}
            for _ in range(args.repeats):
                for name, mix in variants.items():
                    start = time.perf_counter()
                    mix(weights, local)
                    seconds[name].append(time.perf_counter() - start)
            difference = float((batched(weights, local) - mix_by_multiply_adds(weights, local)).abs().max())
            rows.append(
                {
                    "kept_parts": kept,
                    **{f"{name}_ms": round(float(np.median(s)) * 1e3, 3) for name, s in seconds.items()},
                    "max_difference": difference,
                    "decoder_uses": "multiply_adds" if kept < MIX_LOOP_PARTS else "batched_product",
                }
            )
    print(
        json.dumps(
            {
                "points": args.points,
                "heads": HEADS,
                "features": FEATURES,
                "threads": torch.get_num_threads(),
                "cpu": cpu_description(),
                "mix_loop_parts": MIX_LOOP_PARTS,
                "rows": rows,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
