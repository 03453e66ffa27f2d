"""Decoder calls padded to a few sizes against calls of any size, printed as one JSON object.

oneDNN builds its matmul kernels per input shape, so a decoder call with a point count
it has not seen costs more than one it has. The coarse-to-fine sampler and an edit's
update call the decoder with whatever number of samples they need, so most calls have a
new size. The CPU backends therefore pad every call to
:func:`splice_backends.torch_backend.padded_size`. This script compares both in one
run, alternating which goes first:

* ``calls``: a steady-state decoder call of a size seen before against one of a new size
  (the sample chair, 200-280 points);
* ``edit_seconds``: the editor's path after a drag. ``--edits`` distinct moves of one
  part of the sample chair (and of ``partnet_2320`` when the data folder is there), each
  meshed at 64³ as an update of the mesh before the edit. Every move is new, so its call
  sizes are too;
* ``full_seconds``: the same edited shapes meshed from scratch at 64³.

``max_logit_difference`` checks that padding leaves the decoded grids alone.

    python benchmarks/call_sizes.py [--data ../shared/data] [--edits 8] [--backend torchscript]

Timings are only meaningful on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch


def edited_shapes(shape, count: int, seed: int) -> list:
    """``count`` shapes, each ``shape`` with one valid part moved by a random offset."""
    from splice_core.editor import Editor

    rng = np.random.default_rng(seed)
    valid = list(shape.valid_indices)
    out = []
    for _ in range(count):
        editor = Editor(shape)
        offset = tuple(float(v) for v in rng.uniform(-0.05, 0.05, size=3).round(4))
        editor.apply("move", parts=int(rng.choice(valid)), offset=offset)
        out.append(editor.shape)
    return out


def call_costs(model, shape, repeats: int = 40) -> dict:
    """Milliseconds per decoder call: one size again and again, against a new size each call."""
    from splice_neural.decoding import make_backend

    backend = make_backend("eager", model, precision="bf16", call_bucket=None)
    h = backend.embed(shape).h
    valid = torch.ones(1, h.shape[1], dtype=torch.bool)
    generator = torch.Generator().manual_seed(0)

    def per_call(sizes) -> float:
        with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16):
            start = time.perf_counter()
            for n in sizes:
                model.decode(h, valid, torch.rand(1, n, 3, generator=generator) - 0.5)
        return (time.perf_counter() - start) / len(sizes) * 1000

    per_call([256] * 5)
    seen, new = [], []
    for round_ in range(3):
        seen.append(round(per_call([256] * repeats), 2))
        new.append(round(per_call([200 + 1000 * round_ + k for k in range(repeats)]), 2))
    return {"seen_size_ms": seen, "new_size_ms": new}


def timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def main() -> None:
    from splice_neural.decoding import decode_mesh, load_model, make_backend
    from splice_neural.encoding import encode_file
    from splice_neural.samples import encode_sample

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--edits", type=int, default=8, help="distinct moves per shape")
    parser.add_argument("--backend", default="torchscript", choices=("eager", "torchscript"))
    parser.add_argument("--precision", default="bf16", choices=("fp32", "bf16"))
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    model = load_model()
    shapes = {"sample-chair": encode_sample(model)}
    real = Path(args.data) / "chair" / "test" / "partnet_2320.npz"
    if real.exists():
        shapes["partnet_2320"] = encode_file(model, real)
    report: dict = {
        "threads": torch.get_num_threads(),
        "backend": args.backend,
        "precision": args.precision,
        "resolution": args.resolution,
        "calls": call_costs(model, shapes["sample-chair"]),
        "shapes": {},
    }
    variants = {
        name: make_backend(args.backend, model, precision=args.precision, call_bucket=bucket)
        for name, bucket in (("any_size", None), ("padded", "auto"))
    }
    for name, shape in shapes.items():
        before = {key: decode_mesh(shape, backend, resolution=args.resolution) for key, backend in variants.items()}
        rows = {key: {"edit_seconds": [], "full_seconds": []} for key in variants}
        difference = 0.0
        for index, after in enumerate(edited_shapes(shape, args.edits, args.seed)):
            grids = {}
            for key in list(variants) if index % 2 == 0 else list(reversed(variants)):
                backend = variants[key]
                update = {"previous": before[key], "previous_shape": shape}
                seconds, _ = timed(lambda b=backend, a=after, u=update: decode_mesh(a, b, args.resolution, **u))
                rows[key]["edit_seconds"].append(round(seconds, 4))
                seconds, full = timed(lambda b=backend, a=after: decode_mesh(a, b, resolution=args.resolution))
                rows[key]["full_seconds"].append(round(seconds, 4))
                grids[key] = full.grid.volume
            difference = max(difference, float(np.abs(grids["any_size"] - grids["padded"]).max()))
        summary: dict = {
            key: {
                "edit_median_s": round(float(np.median(r["edit_seconds"])), 4),
                "full_median_s": round(float(np.median(r["full_seconds"])), 4),
                **r,
            }
            for key, r in rows.items()
        }
        for kind in ("edit", "full"):
            summary[f"{kind}_speedup"] = round(
                summary["any_size"][f"{kind}_median_s"] / summary["padded"][f"{kind}_median_s"], 3
            )
        summary["max_logit_difference"] = difference
        report["shapes"][name] = summary
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
