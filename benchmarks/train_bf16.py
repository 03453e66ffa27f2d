"""Training throughput, fp32 vs bf16 autocast, on the default model (prints JSON).

Runs real optimisation steps (batch building included) of ``TrainConfig`` on synthetic
6-box chairs (or a prepared data cache with ``--data``), alternating fp32 and bf16
rounds so both see the same machine load, and reports steps/minute and points/second
for each plus the machine's fp32/bf16 matmul rate measured in the same run (the CPUs
are shared, so absolute numbers drift; compare within one run).

    python benchmarks/train_bf16.py [--data CACHE] [--steps 8] [--rounds 3]
        [--config '{"batch_shapes": 8}'] [--threads N]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import torch

from splice_neural.train.config import TrainConfig
from splice_neural.train.distributed import DistributedContext, available_cpus
from splice_neural.train.synthetic_records import make_box_chair, sample_box_points
from splice_neural.train.trainer import Trainer


def matmul_rate(dtype: torch.dtype, size: int = 2048, repeats: int = 5) -> float:
    """GFLOP/s of a square matmul."""
    a = torch.randn(size, size).to(dtype)
    b = torch.randn(size, size).to(dtype)
    a @ b
    start = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2 * size**3 * repeats / (time.perf_counter() - start) / 1e9


def load_records(args: argparse.Namespace, config: TrainConfig):
    if args.data:
        from splice_neural.data import RecordDataset

        return RecordDataset(args.data, split="train"), None
    rng = np.random.default_rng(0)
    resolution = config.model.voxel_resolution
    records = [make_box_chair(rng, resolution, 64) for _ in range(16)]
    return records, sample_box_points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=None)
    parser.add_argument("--steps", type=int, default=8, help="timed steps per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--config", default="{}", help="TrainConfig overrides (JSON)")
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--out", default="/tmp/splice_bench_train")
    args = parser.parse_args()

    base = TrainConfig().merged({**json.loads(args.config), "progress": False, "num_threads": args.threads})
    records, sampler = load_records(args, base)
    trainers = {
        name: Trainer(base.merged({"bf16": bf16}), records, [], f"{args.out}/{name}",
                      sampler=sampler, context=DistributedContext())
        for name, bf16 in (("fp32", False), ("bf16", True))
    }  # fmt: skip
    for trainer in trainers.values():
        trainer.train_step()  # warm-up
    times: dict[str, list[float]] = {name: [] for name in trainers}
    for _ in range(args.rounds):
        for name, trainer in trainers.items():
            start = time.perf_counter()
            for _ in range(args.steps):
                trainer.train_step()
            times[name].append((time.perf_counter() - start) / args.steps)
    points = base.batch_shapes * (base.n_uniform + base.n_surface)
    result = {
        "machine": platform.processor() or platform.machine(),
        "cpus": available_cpus(),
        "torch_threads": torch.get_num_threads(),
        "data": args.data or "synthetic 6-box chairs",
        "batch_shapes": base.batch_shapes,
        "points_per_step": points,
        "matmul_gflops": {"fp32": matmul_rate(torch.float32), "bf16": matmul_rate(torch.bfloat16)},
    }
    for name, rounds in times.items():
        best = min(rounds)
        result[name] = {
            "seconds_per_step_rounds": rounds,
            "steps_per_minute": 60.0 / best,
            "points_per_second": points / best,
        }
    result["bf16_speedup"] = min(times["fp32"]) / min(times["bf16"])
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
