"""Coarse-to-fine's last level on fine cells against whole coarse cells (one JSON object).

Three variants in one process, alternating (``--repeats`` rounds, medians):

* ``coarse_cells``: every fine sample of a marked coarse cell (``fine_band=None``, the
  rule before :mod:`splice_neural.meshing.fine_cells`), the slope band measured across
  skipped samples too (as it was then);
* ``fine_cells``: the fine cells near the interpolated surface and then every
  straddling fine cell with an unqueried corner, the slope as in ``coarse_cells``;
* ``current``: the default, ``fine_cells`` with the slope band measured between the
  field's own samples only (``skipped``: the step to empty space is not a slope).

Per shape and resolution: mesh time, decoder queries, sign disagreement with a dense
grid and face count. With ``--edits``: move (0.06, 0, 0.04), turn 20° and scale ×1.2 of
the shape's smallest and largest part at 64³, each variant updating a previous mesh of
its own, timed, with the update's IoU against that variant's full decode.

    python benchmarks/fine_cells.py [--shapes partnet_2320 partnet_3223 sample]
        [--resolutions 64 128] [--checkpoint fast] [--repeats 3] [--edits]

Timings are only meaningful on a quiet machine; compare the columns of one run.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import sys

import torch
from editor_latency import smallest_and_largest
from meshing import EDITS, edit_targets, edited, sign_comparison, timed_alternately

import splice_neural.meshing.mesh as mesh_module
from splice_backends.hardware import cpu_description
from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.meshing.coarse_to_fine import coarse_to_fine_logits
from splice_neural.samples import encode_sample

VARIANTS = ("coarse_cells", "fine_cells", "current")


def _without_skipped(field_fn, resolution, **options):
    """The sampler with the slope band measured across skipped samples too."""
    options.pop("skipped", None)
    return coarse_to_fine_logits(field_fn, resolution, **options)


@contextlib.contextmanager
def sampler(variant: str):
    """Decode with the named variant's sampler (the module's default is ``current``)."""
    saved = mesh_module.coarse_to_fine_logits
    if variant == "coarse_cells":
        mesh_module.coarse_to_fine_logits = functools.partial(_without_skipped, fine_band=None)
    elif variant == "fine_cells":
        mesh_module.coarse_to_fine_logits = _without_skipped
    try:
        yield
    finally:
        mesh_module.coarse_to_fine_logits = saved


def decode_with(variant: str, shape, backend, resolution: int, **options):
    with sampler(variant):
        return decode_mesh(shape, backend, resolution=resolution, **options)


def mesh_rows(backend, name: str, shape, resolutions: list[int], repeats: int) -> list[dict]:
    rows = []
    for resolution in resolutions:
        dense = decode_mesh(shape, backend, resolution=resolution, method="dense").grid.volume > 0

        def run(variant: str, _unused, resolution=resolution):
            return decode_with(variant, shape, backend, resolution)

        timings, results = timed_alternately({variant: None for variant in VARIANTS}, run, repeats)
        row = {"shape": name, "resolution": resolution, "dense_samples": int(dense.size)}
        for variant in VARIANTS:
            result = results[variant]
            row[variant] = {
                **timings[variant],
                "sign_flips_vs_dense": int(((result.grid.volume > 0) != dense).sum()),
                "faces": len(result.mesh.faces),
            }
        row["query_ratio"] = round(row["current"]["queries"] / row["coarse_cells"]["queries"], 3)
        print(json.dumps(row), file=sys.stderr, flush=True)
        rows.append(row)
    return rows


def edit_rows(backend, name: str, shape, repeats: int, resolution: int = 64) -> list[dict]:
    befores = {variant: decode_with(variant, shape, backend, resolution) for variant in VARIANTS}
    rows = []
    for pick, index in smallest_and_largest(shape).items():
        for op in EDITS:
            after = edited(shape, index, op)

            def update(variant: str, _unused, after=after):
                return decode_with(variant, after, backend, resolution, previous=befores[variant], previous_shape=shape)

            timings, results = timed_alternately({variant: None for variant in VARIANTS}, update, repeats)
            row = {"shape": name, "part": pick, "label": str(shape.parts[index].label), "op": op}
            for variant in VARIANTS:
                full = decode_with(variant, after, backend, resolution).grid
                agreement = sign_comparison(results[variant].grid, full)
                row[variant] = {
                    **timings[variant],
                    "iou_vs_full": agreement["iou_update_vs_full"],
                    "flips_outside_band": agreement["sign_flips_outside_band"],
                }
            print(json.dumps(row), file=sys.stderr, flush=True)
            rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", nargs="+", default=["partnet_2320", "partnet_3223", "sample"])
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--checkpoint", default="fast")
    parser.add_argument("--resolutions", nargs="+", type=int, default=[64, 128])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--edits", action="store_true", help="also time edit updates at 64³")
    args = parser.parse_args()
    encoder = load_model("default")
    shapes = edit_targets(encoder, args.data, [name for name in args.shapes if name != "sample"])
    if "sample" in args.shapes:
        shapes.append(("sample-chair", encode_sample(encoder)))
    backend = make_backend("torchscript", model=load_model(args.checkpoint), device="cpu")
    meshes, edits = [], []
    for name, shape in shapes:
        meshes += mesh_rows(backend, name, shape, args.resolutions, args.repeats)
        if args.edits:
            edits += edit_rows(backend, name, shape, args.repeats)
    print(
        json.dumps(
            {
                "checkpoint": args.checkpoint,
                "backend": "torchscript",
                "repeats": args.repeats,
                "threads": torch.get_num_threads(),
                "cpu": cpu_description(),
                "meshes": meshes,
                "edits": edits,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
