"""Edit-to-mesh for every part of a shape, the one-run update against the flood fill (one JSON object).

The issue's target is an edit re-meshed in at most 150 ms for *every* part of the
benchmark chair, so this moves (0.06, 0, 0.04), turns (20° about y) and scales (×1.2)
each part in turn and times the update at 64³ (TorchScript, the bundled ``fast``
decoder, ``--repeats`` alternating rounds, medians), two ways in one process:

* ``one_run``: what ``decode_mesh`` does for a decoder with an attention window R ≤ 3
  (:func:`~splice_neural.meshing.incremental.resample_after_edit` with ``window``): the
  seeds are the whole region, one sampler run;
* ``fill``: the same update with the window withheld, so it takes the flood fill that a
  decoder without a window needs (the path every update took before).

Per edit it also reports the queries of both and of a full decode, and checks the
one-run update against a full decode: grid IoU and sign flips away from the surface
band (``|logit| >= 0.6``).

    python benchmarks/edit_every_part.py [--shape partnet_2320] [--repeats 5] [--checkpoint fast]

``--shape sample`` edits the bundled sample chair. Timings are only meaningful on a
quiet machine; compare the columns of one run.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time

import numpy as np
import torch
from meshing import EDITS, edit_targets, edited, sign_comparison, timed_alternately

import splice_neural.decoding as decoding
import splice_neural.meshing.mesh as mesh_module
from splice_backends.hardware import cpu_description
from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.samples import encode_sample


class WithoutWindow:
    """Context manager: the update takes the flood fill, as for a decoder without a
    window (everything else, such as the space skipped beyond R σ, unchanged)."""

    def __enter__(self) -> None:
        self.saved = mesh_module.resample_after_edit
        mesh_module.resample_after_edit = lambda *args, **kwargs: self.saved(*args, **{**kwargs, "window": 0.0})

    def __exit__(self, *exc) -> None:
        mesh_module.resample_after_edit = self.saved


def edit_row(backend, shape, before, index: int, op: str, repeats: int, resolution: int) -> dict:
    after = edited(shape, index, op)

    def update(variant: str, _backend):
        with WithoutWindow() if variant == "fill" else contextlib.nullcontext():
            return decode_mesh(after, backend, resolution=resolution, previous=before, previous_shape=shape)

    timings, results = timed_alternately({"one_run": backend, "fill": backend}, update, repeats)
    full = decode_mesh(after, backend, resolution=resolution).grid
    agreement = sign_comparison(results["one_run"].grid, full)
    return {
        "part": index,
        "label": str(shape.parts[index].label),
        "op": op,
        **{f"{variant}_median_s": timing["median_s"] for variant, timing in timings.items()},
        **{f"{variant}_queries": timing["queries"] for variant, timing in timings.items()},
        "full_queries": int(full.queries),
        "iou_vs_full": agreement["iou_update_vs_full"],
        "flips_outside_band": agreement["sign_flips_outside_band"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", default="partnet_2320", help="a real test chair, or 'sample'")
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--checkpoint", default="fast")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--quick", action="store_true", help="2 repeats, 32³, the sample chair's first 2 parts")
    args = parser.parse_args()
    repeats, resolution = (2, 32) if args.quick else (args.repeats, args.resolution)
    encoder = load_model("default")
    if args.shape == "sample" or args.quick:
        name, shape = "sample-chair", encode_sample(encoder)
    else:
        found = edit_targets(encoder, args.data, [args.shape])
        if not found:
            sys.exit(f"no chair/test/{args.shape}.npz under {args.data}")
        name, shape = found[0]
    backend = make_backend("torchscript", model=load_model(args.checkpoint), device="cpu")
    before = decode_mesh(shape, backend, resolution=resolution)
    full_seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        decode_mesh(shape, backend, resolution=resolution)
        full_seconds.append(time.perf_counter() - start)
    indices = range(2) if args.quick else range(len(shape.parts))
    rows = []
    for index in indices:
        for op in EDITS:
            rows.append(edit_row(backend, shape, before, index, op, repeats, resolution))
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    worst = {variant: max(row[f"{variant}_median_s"] for row in rows) for variant in ("one_run", "fill")}
    print(
        json.dumps(
            {
                "shape": name,
                "parts": len(shape.parts),
                "checkpoint": args.checkpoint,
                "decoder_window": decoding.attention_window(backend),
                "resolution": resolution,
                "repeats": repeats,
                "threads": torch.get_num_threads(),
                "cpu": cpu_description(),
                "full_decode_median_s": round(float(np.median(full_seconds)), 3),
                "worst_median_s": worst,
                "min_iou_vs_full": min(row["iou_vs_full"] for row in rows),
                "flips_outside_band": sum(row["flips_outside_band"] for row in rows),
                "rows": rows,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
