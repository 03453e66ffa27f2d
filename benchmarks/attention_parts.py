"""Attention restricted to each point's K nearest parts against all parts, as one JSON object.

For real test shapes (chairs with many parts first) the decoder is evaluated densely on
the ``--resolution`` corner grid of the decoding box with every part (``attention_parts
= 0``) and with each K of ``--parts``. Reported per shape and K: the samples whose
occupancy sign changes (the bound ``DEFAULT_ATTENTION_PARTS`` is held to: at most 0.1 %
of the grid, the same as for bf16), the largest logit change overall and within
``NEAR_SURFACE`` logits of the surface; and, interleaved on one 8192-point call of
points near the shape, the decoder's points per second with all parts and with K.
``scaling``: the same speed comparison on shapes of ``--scaling`` part counts (the first
shape's parts drawn with replacement, moved to random places in the box) for 16,384
points uniform in the box, where all parts' cost grows with the count.

    python benchmarks/attention_parts.py [--checkpoint fast] [--parts 4 6 8] [--shapes partnet_2320 partnet_3223]

Agreement can be measured on a busy machine; the speed columns only on a quiet one.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from splice_backends.eager import EagerBackend
from splice_backends.hardware import cpu_description
from splice_neural.decoding import load_model
from splice_neural.encoding import encode_file
from splice_neural.meshing.corner_grid import dense_logits

#: |logit| (all parts) below this counts as near the surface.
NEAR_SURFACE = 3.0
#: The many-part real test chairs, and one with 11 parts.
DEFAULT_SHAPES = ("partnet_2320", "partnet_3223", "partnet_37107")


def agreement(full: np.ndarray, restricted: np.ndarray) -> dict:
    """Sign changes and logit changes of ``restricted`` against ``full`` (same samples)."""
    flips = (full > 0) != (restricted > 0)
    change = np.abs(full - restricted)
    near = np.abs(full) < NEAR_SURFACE
    return {
        "sign_flips": int(flips.sum()),
        "sign_flip_rate": round(float(flips.mean()), 7),
        "max_abs_logit_change": round(float(change.max()), 4),
        "max_abs_logit_change_near_surface": round(float(change[near].max(initial=0.0)), 4),
    }


def decoder_rate(model, h: torch.Tensor, points: torch.Tensor, parts: int, repeats: int = 5) -> float:
    """Median points per second of ``repeats`` decoder calls (after one warm-up)."""
    valid = torch.ones(1, h.shape[1], dtype=torch.bool)
    seconds = []
    with torch.inference_mode():
        model.decode(h, valid, points, parts)
        for _ in range(repeats):
            start = time.perf_counter()
            model.decode(h, valid, points, parts)
            seconds.append(time.perf_counter() - start)
    return points.shape[1] / float(np.median(seconds))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder or bundled name (default: default)")
    parser.add_argument("--data", default="../shared/data", help="the real data folder")
    parser.add_argument("--shapes", nargs="*", default=list(DEFAULT_SHAPES), help="chair test records by name")
    parser.add_argument("--parts", nargs="*", type=int, default=[4, 6, 8], help="the K to compare")
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--rounds", type=int, default=3, help="interleaved speed rounds")
    parser.add_argument("--scaling", nargs="*", type=int, default=[4, 16, 48], help="part counts for the scaling rows")
    args = parser.parse_args()
    model = load_model(args.checkpoint)
    rng = np.random.default_rng(0)
    report = {
        "checkpoint": args.checkpoint or "default",
        "cpu": cpu_description(),
        "threads": torch.get_num_threads(),
        "resolution": args.resolution,
        "shapes": [],
    }
    first = None
    for name in args.shapes:
        shape = encode_file(model, Path(args.data) / "chair" / "test" / f"{name}.npz")
        first = shape if first is None else first
        row = {"shape": name, "parts": shape.n_valid, "by_k": {}}
        full_backend = EagerBackend(model, device="cpu", attention_parts=0)
        full = dense_logits(full_backend.field(shape, with_attention=False), args.resolution).volume.reshape(-1)
        for k in args.parts:
            backend = EagerBackend(model, device="cpu", attention_parts=k)
            restricted = dense_logits(backend.field(shape, with_attention=False), args.resolution).volume.reshape(-1)
            row["by_k"][str(k)] = agreement(full, restricted)
        # Speed on points near the shape (where the mesher asks): jittered part centres.
        h = full_backend.embed(shape).h
        centres = np.stack([shape[i].g.center for i in shape.valid_indices])
        near = centres[rng.integers(0, len(centres), 8192)] + rng.normal(0, 0.08, (8192, 3))
        points = torch.from_numpy(near.astype(np.float32))[None]
        rates: dict[str, list[float]] = {"all": [], **{str(k): [] for k in args.parts}}
        for _ in range(args.rounds):
            rates["all"].append(decoder_rate(model, h, points, 0))
            for k in args.parts:
                rates[str(k)].append(decoder_rate(model, h, points, k))
        row["points_per_second_median"] = {key: round(float(np.median(v))) for key, v in rates.items()}
        report["shapes"].append(row)
        print(json.dumps(row), flush=True)
    report["scaling"] = scaling(model, first, args.scaling, max(args.parts), args.rounds, rng)
    print(json.dumps(report, indent=2))


def scaling(model, shape, counts: list[int], parts: int, rounds: int, rng: np.random.Generator) -> list[dict]:
    """Points per second with all parts and with ``parts``, for shapes of ``counts`` parts."""
    backend = EagerBackend(model, device="cpu", attention_parts=0)
    h_all = backend.embed(shape).h  # (1, P, H): the last 15 numbers are each part's packed pose
    points = torch.from_numpy(rng.uniform(-0.55, 0.55, (1, 16384, 3)).astype(np.float32))
    rows = []
    for count in counts:
        h = h_all[:, rng.integers(0, h_all.shape[1], count)].clone()
        h[0, :, -15:-12] = torch.from_numpy(rng.uniform(-0.4, 0.4, (count, 3)).astype(np.float32))  # centres
        rates: dict[str, list[float]] = {"all": [], str(parts): []}
        for _ in range(rounds):
            rates["all"].append(decoder_rate(model, h, points, 0))
            rates[str(parts)].append(decoder_rate(model, h, points, parts))
        medians = {key: round(float(np.median(v))) for key, v in rates.items()}
        rows.append({"parts": count, "points_per_second_median": medians})
        print(json.dumps(rows[-1]), flush=True)
    return rows


if __name__ == "__main__":
    main()
