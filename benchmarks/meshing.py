"""Decoding speed on the shipped checkpoint and real test shapes, printed as one JSON object.

Measured in one run, so every comparison shares the machine's state:

* seconds and field queries per mesh at each resolution: the mesh as the CLI decodes it
  (empty space skipped, :mod:`splice_neural.meshing.empty_space`, and coarse-to-fine from
  16³), the previous coarse-to-fine (32³ start, fixed band 4, every level dilated, the
  whole box asked) and a dense evaluation; the mesh's sign disagreement with the dense
  grid (share of grid samples, must be ≤ 0.1 %, and how much of it is floaters in skipped
  space) and the IoU of the inside-voxel sets;
* decoder points/second: eager / TorchScript / ONNX Runtime × fp32 / bf16 (bf16 is
  torch's CPU autocast; ONNX Runtime runs fp32 only, so its bf16 entry says why it is
  missing), each backend at ``torch.get_num_threads()`` threads; on a CPU without bf16
  matrix units the bf16 variants and the bf16 GEMM are not run (emulated bf16 is about
  10× slower than fp32) and ``variants_not_run`` says so;
* the same machine's fp32 and bf16 matrix-multiply rate (4096² GEMM), and each decoder
  variant's achieved FLOP rate as a fraction of the peak of its precision (FLOPs
  counted with torch's FlopCounterMode on the eager decoder);
* where one decoder call spends its time (torch profiler, top operators), and the
  stages of a 64³ mesh (grid sampling, marching cubes, colouring);
* colouring faces from grid labels vs querying face centroids: agreement and time;
* edit-to-mesh updates at 64³: move / rotate / scale of the smallest and the largest
  part (and the largest seat and leg by label) of the sample chair (encoded by the
  checkpoint measured) and the edit shapes (``--edit-shapes``, default partnet_3223),
  full re-decode vs the update (:mod:`splice_neural.meshing.incremental`: the samples
  where the edited part's attention weight exceeds the bound), and the same for the
  previous update (the parts' ellipsoids at 3 σ + 0.06 on the previous coarse-to-fine):
  queries, the share of the grid re-evaluated, sign flips against the full re-decode (in
  all, and away from the surface band ``|logit| >= 0.6``), the largest logit error and
  the IoU;
* editor release-to-mesh through the server's HTTP API (``benchmarks/editor_latency.py``):
  ``POST /api/transform`` then ``GET /api/mesh`` for the smallest and largest part, on
  the fastest decoder variant measured (eager at ``--precision auto`` without the
  throughput section).

The ``mesh_*`` numbers go through ``decode_mesh(follow_shape=True)`` as the CLI does (the
decoding box, grown around parts that left it); each row says which grid was used.

    python benchmarks/meshing.py [--shapes 2] [--resolutions 64 128] [--dense-max 128]
    python benchmarks/meshing.py --checkpoint training/v2/checkpoint   # another checkpoint
    python benchmarks/meshing.py --only meshing edits   # just those sections
    python benchmarks/meshing.py --quick   # a small end-to-end run that checks the script works

Timings are only meaningful on a quiet machine; ``--quick`` numbers are not results.
Without the real data folder the bundled sample shapes are used (``shapes`` says so).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import attrs
import numpy as np
import torch
from editor_latency import part_volumes, release_to_mesh, smallest_and_largest

from splice_backends.hardware import cpu_description, cpu_has_bf16_units
from splice_core.errors import InvalidValueError, MissingDependencyError
from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.meshing.coarse_to_fine import coarse_to_fine_logits
from splice_neural.meshing.corner_grid import GridSpec, dense_logits
from splice_neural.meshing.grid_field import GridField
from splice_neural.metrics.iou import iou

#: The coarse-to-fine settings before the 16³ start (for the "legacy" columns).
LEGACY_C2F = {
    "coarse_resolution": 32,
    "band": 4.0,
    "slope_band": 0.0,
    "final_dilation": 1,
    "follow_surface": False,
    "fine_band": None,
}
#: |logit| below which a sign flip counts as inside the surface band (the update's bound).
SURFACE_BAND = 0.6
#: The edits the benchmarks time, by op name: the parameters of each.
EDITS = {
    "move": {"offset": (0.06, 0.0, 0.04)},
    "rotate": {"axis": (0, 1, 0), "degrees": 20.0},
    "scale": {"factors": 1.2},
}
#: Timed meshes per (shape, resolution) after the first (see ``meshing_rows``).
MESH_REPEATS = 3
SECTIONS = ("throughput", "meshing", "profile", "colouring", "edits", "editor")

#: Decoder variants measured for throughput, in report order.
BACKENDS = ("eager", "torchscript", "onnx")
PRECISIONS = ("fp32", "bf16")

#: What ``--quick`` changes: one shape, small grids and batches (checks the script runs).
QUICK = {
    "shapes": 1,
    "resolutions": [32, 64],
    "dense_max": 32,
    "throughput_points": 4096,
    "matmul_size": 512,
    "edit_resolution": 32,
    "profile_points": 2048,
    "edit_shapes": [],
    "editor_repeats": 2,
}


def matmul_rate(dtype: torch.dtype, size: int = 4096, repeats: int = 3) -> float:
    """Best GFLOP/s of a size² GEMM in ``dtype``."""
    a = torch.randn(size, size, dtype=dtype)
    b = torch.randn(size, size, dtype=dtype)
    torch.matmul(a, b)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        torch.matmul(a, b)
        best = min(best, time.perf_counter() - start)
    return 2 * size**3 / best / 1e9


def decoder_flops_per_point(backend, shape) -> float:
    """FLOPs of one decoder call divided by its points (torch's FLOP counter)."""
    from torch.utils.flop_counter import FlopCounterMode

    embedding = backend.embed(shape)
    points = torch.rand(1, 4096, 3) - 0.5
    valid = torch.ones(1, embedding.h.shape[1], dtype=torch.bool)
    with FlopCounterMode(display=False) as counter, torch.inference_mode():
        backend.model.decode(embedding.h, valid, points)
    return counter.get_total_flops() / 4096


def points_per_second(backend, shape, n: int = 65536, repeats: int = 2) -> float:
    """Best of ``repeats`` timed ``occupancy`` calls of n points (after one warm-up call)."""
    embedding = backend.embed(shape)
    points = np.random.default_rng(0).uniform(-0.55, 0.55, (n, 3)).astype(np.float32)
    backend.occupancy(embedding, points[:4096])
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        backend.occupancy(embedding, points)
        best = min(best, time.perf_counter() - start)
    return n / best


def build_variant(name: str, model, precision: str) -> tuple[object | None, str | None]:
    """The backend ``name`` at ``precision``, or (None, why not) when it cannot run that way here."""
    try:
        return make_backend(name, model=model, device="cpu", precision=precision), None
    except (InvalidValueError, MissingDependencyError) as error:
        return None, str(error)


#: Why bf16 variants are not run on a CPU without bf16 matrix units.
NO_BF16_UNITS = (
    "this CPU has no bf16 matrix units (AMX or AVX-512-BF16): torch emulates bf16 there, "
    "about 10x slower than fp32 (and a 4096^2 bf16 GEMM takes minutes), so --precision auto decodes in fp32"
)


def throughput(model, shape, n: int, flops: float, peaks: dict) -> tuple[dict, dict, dict]:
    """Points/s, fraction of the precision's matmul peak, and skipped variants, per ``backend_precision``."""
    rates, fractions, skipped = {}, {}, {}
    for name in BACKENDS:
        for precision in PRECISIONS:
            key = f"{name}_{precision}"
            if precision not in peaks and name != "onnx":  # onnx says why itself
                skipped[key] = NO_BF16_UNITS
                continue
            backend, why = build_variant(name, model, precision)
            if backend is None:
                skipped[key] = why
                continue
            rates[key] = round(points_per_second(backend, shape, n))
            fractions[key] = round(rates[key] * flops / 1e9 / peaks[precision], 3)
    return rates, fractions, skipped


def decoder_profile(backend, shape, n: int = 16384, top: int = 8) -> list[dict]:
    """Share of self CPU time of the top operators in one ``occupancy`` call of n points."""
    from torch.profiler import ProfilerActivity, profile

    embedding = backend.embed(shape)
    points = np.random.default_rng(1).uniform(-0.55, 0.55, (n, 3)).astype(np.float32)
    backend.occupancy(embedding, points)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        backend.occupancy(embedding, points)
    events = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in events)
    return [{"op": e.key, "share": round(e.self_cpu_time_total / total, 3), "calls": e.count} for e in events[:top]]


def colouring(backend, shape, resolution: int = 64) -> dict:
    """Faces coloured from grid labels vs by querying each face centroid."""
    out = {}
    results = {}
    for color_at in ("faces", "grid"):
        start = time.perf_counter()
        results[color_at] = decode_mesh(shape, backend, resolution=resolution, color_at=color_at)
        out[f"{color_at}_seconds"] = round(time.perf_counter() - start, 3)
        out[f"{color_at}_queries"] = int(results[color_at].queries)
    out["face_agreement"] = round(float(np.mean(results["grid"].face_part == results["faces"].face_part)), 4)
    out["stages_seconds_grid_colouring"] = {k: round(v, 3) for k, v in results["grid"].timings.items()}
    return out


def legacy_grid(field, spec: GridSpec, previous=None, stale=None):
    """The previous coarse-to-fine (:data:`LEGACY_C2F`, the whole box asked), optionally
    reusing ``previous`` outside ``stale`` as the previous update did."""
    wrapper = GridField(field, spec, record_labels=False, previous=previous, stale=stale)
    grid = coarse_to_fine_logits(wrapper, spec.resolution, bounds=spec.bounds, **LEGACY_C2F)
    return attrs.evolve(grid, queries=wrapper.queried)


def sign_comparison(update, full) -> dict:
    """Sign flips of ``update`` against ``full`` (same grid), the largest logit error where
    both were evaluated, and the IoU of the inside sets."""
    a, b = full.volume > 0, update.volume > 0
    flips = a != b
    both = update.evaluated & full.evaluated
    return {
        "sign_flips": int(flips.sum()),
        "sign_flips_outside_band": int((flips & (np.abs(full.volume) >= SURFACE_BAND)).sum()),
        "max_abs_logit_error": round(float(np.abs(update.volume - full.volume)[both].max(initial=0.0)), 4),
        "iou_update_vs_full": round(iou(a, b), 5),
    }


def edited(shape, index: int, op: str):
    """``shape`` after the benchmark's ``op`` (:data:`EDITS`) of part ``index``."""
    from splice_core.editor import Editor

    editor = Editor(shape)
    editor.apply(op, parts=index, **EDITS[op])
    return editor.shape


def edit_picks(shape) -> dict[str, int]:
    """Parts to edit: the smallest and largest by Gaussian volume, and the largest seat and leg by label."""
    volumes = part_volumes(shape)
    picks = smallest_and_largest(shape)
    for word in ("seat", "leg"):
        labelled = [i for i in volumes if word in str(shape.parts[i].label)]
        if labelled:
            picks[word] = max(labelled, key=volumes.get)
    return picks


def incremental_updates(backend, shape, name: str, resolution: int = 64) -> list[dict]:
    """Edit-to-mesh after move / rotate / scale: full re-decode vs the update, and the
    previous update (ellipsoids at 3 σ + 0.06 on the previous coarse-to-fine)."""
    from splice_neural.meshing.incremental import edit_stale_region

    before = decode_mesh(shape, backend, resolution=resolution)
    spec = before.grid.spec
    legacy_before = legacy_grid(backend.field(shape, with_attention=False), spec)
    rows = []
    for which, index in edit_picks(shape).items():
        for op in EDITS:
            after = edited(shape, index, op)
            start = time.perf_counter()
            full = decode_mesh(after, backend, resolution=resolution)
            t_full = time.perf_counter() - start
            start = time.perf_counter()
            update = decode_mesh(after, backend, resolution=resolution, previous=before, previous_shape=shape)
            t_update = time.perf_counter() - start
            field = backend.field(after, with_attention=False)
            legacy_full = legacy_grid(field, spec)
            stale = edit_stale_region(spec, shape, after)
            legacy_update = legacy_grid(field, spec, previous=legacy_before, stale=stale)
            rows.append(
                {
                    "shape": name,
                    "part": which,
                    "index": index,
                    "label": shape.parts[index].label,
                    "op": op,
                    "full_seconds": round(t_full, 3),
                    "full_queries": int(full.grid_queries),
                    "update_seconds": round(t_update, 3),
                    "update_queries": int(update.grid_queries),
                    "update_share_of_full": round(update.grid_queries / max(1, full.grid_queries), 3),
                    "grid_share_reevaluated": round(update.grid_queries / spec.size, 4),
                    **sign_comparison(update.grid, full.grid),
                    "legacy": {
                        "full_queries": int(legacy_full.queries),
                        "update_queries": int(legacy_update.queries),
                        "grid_share_reevaluated": round(legacy_update.queries / spec.size, 4),
                        "stale_region_share": round(float(stale.mean()), 4),
                        **sign_comparison(legacy_update, legacy_full),
                    },
                }
            )
    return rows


def meshing_rows(backend, shape, name: str, resolutions: list[int], dense_max: int) -> list[dict]:
    """The mesh as decoded (empty space skipped, 16³ coarse-to-fine) against the previous
    coarse-to-fine and a dense evaluation of the same grid."""
    from splice_neural.meshing.empty_space import empty_space

    field = backend.field(shape, with_attention=False)
    rows = []
    for resolution in resolutions:
        row = {"shape": name, "resolution": resolution, "backend": backend.name, "precision": backend.precision}
        # The first decode of a shape also builds oneDNN kernels for its part count and
        # call sizes (the editor pays that once per session); the warm median is what
        # every later mesh of the same shape costs.
        seconds = []
        for _ in range(1 + MESH_REPEATS):
            start = time.perf_counter()
            mesh = decode_mesh(shape, backend, resolution=resolution, follow_shape=True)
            seconds.append(time.perf_counter() - start)
        row["mesh_seconds_first_call"] = round(seconds[0], 3)
        row["mesh_seconds_warm_median"] = round(float(np.median(seconds[1:])), 3)
        row["mesh_queries"] = int(mesh.queries)
        spec = mesh.grid.spec
        row["mesh_grid_cells_per_axis"] = int(spec.resolution)
        row["mesh_grid_bounds"] = np.round(spec.bounds, 4).tolist()
        start = time.perf_counter()
        legacy = legacy_grid(field, spec)
        row["legacy_c2f_seconds"] = round(time.perf_counter() - start, 3)
        row["legacy_c2f_queries"] = int(legacy.queries)
        row["skipped_share_of_grid"] = round(float(empty_space(spec, shape).mean()), 4)
        if resolution <= dense_max:
            start = time.perf_counter()
            dense = dense_logits(field, spec.resolution, bounds=spec.bounds)
            row["dense_seconds"] = round(time.perf_counter() - start, 3)
            row["dense_queries"] = int(dense.queries)
            inside, truth = mesh.grid.volume > 0, dense.volume > 0
            wrong = inside != truth
            row["sign_disagreement_vs_dense"] = int(wrong.sum())
            row["sign_disagreement_share"] = round(float(wrong.mean()), 6)
            skipped = mesh.grid.skipped if mesh.grid.skipped is not None else np.zeros(spec.shape, bool)
            row["of_which_floaters_in_skipped_space"] = int((wrong & skipped).sum())
            row["legacy_sign_disagreement_vs_dense"] = int(((legacy.volume > 0) != truth).sum())
            row["iou_mesh_vs_dense"] = round(iou(inside, truth), 5)
        rows.append(row)
    return rows


def load_shapes(model, data: str, count: int) -> tuple[list, list[str]]:
    """Up to ``count`` real test chairs encoded by ``model``; the bundled samples when there are none."""
    from splice_neural.encoding import encode_file

    files = sorted(Path(data).glob("chair/test/*.npz"))[:count]
    if files:
        return [encode_file(model, f) for f in files], [f.name for f in files]
    from splice_core.samples import BUNDLED, sample_shape

    names = list(BUNDLED)[:count]
    return [sample_shape(name) for name in names], [f"bundled:{name}" for name in names]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="../shared/data", help="real data folder (test split is used)")
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--shapes", type=int, default=2, help="real test shapes to mesh")
    parser.add_argument("--resolutions", type=int, nargs="+", default=[64, 128, 256])
    parser.add_argument("--dense-max", type=int, default=128, help="largest resolution meshed densely too")
    parser.add_argument(
        "--edit-shapes", nargs="*", default=["partnet_3223"], help="real test chairs edited besides the sample chair"
    )
    parser.add_argument("--only", nargs="+", choices=SECTIONS, default=list(SECTIONS), help="sections to run")
    parser.add_argument("--quick", action="store_true", help="a small run that checks the script end to end")
    args = parser.parse_args()
    sizes = {
        "shapes": args.shapes,
        "resolutions": args.resolutions,
        "dense_max": args.dense_max,
        "throughput_points": 65536,
        "matmul_size": 4096,
        "edit_resolution": 64,
        "profile_points": 16384,
        "edit_shapes": args.edit_shapes,
        "editor_repeats": 5,
    }
    if args.quick:
        sizes.update(QUICK)

    model = load_model(args.checkpoint)
    shapes, names = load_shapes(model, args.data, sizes["shapes"])
    report: dict = {
        "threads": torch.get_num_threads(),
        "checkpoint": args.checkpoint or "default",
        "cpu": cpu_description(),
        "shapes": names,
        "quick": args.quick,
    }
    fastest = "eager_auto"  # what the CLI decodes with, when throughput is not measured
    if "throughput" in args.only:
        report["matmul_gflops"] = {"fp32": round(matmul_rate(torch.float32, sizes["matmul_size"]), 1)}
        if cpu_has_bf16_units():
            report["matmul_gflops"]["bf16"] = round(matmul_rate(torch.bfloat16, sizes["matmul_size"]), 1)
        flops = decoder_flops_per_point(make_backend("eager", model=model, device="cpu"), shapes[0])
        report["decoder_flops_per_point"] = round(flops)
        peaks = report["matmul_gflops"]
        rates, fractions, skipped = throughput(model, shapes[0], sizes["throughput_points"], flops, peaks)
        report["points_per_second"] = rates
        report["fraction_of_peak"] = fractions
        report["variants_not_run"] = skipped
        report["auto_precision_here"] = make_backend("eager", model=model, device="cpu", precision="auto").precision
        fastest = max(rates, key=rates.get)
    name, precision = fastest.rsplit("_", 1)
    backend = make_backend(name, model=model, device="cpu", precision=precision)

    if "meshing" in args.only:
        from splice_neural.samples import encode_sample

        meshed = [("sample-chair", encode_sample(model)), *zip(names, shapes, strict=True)]
        report["meshing"] = [
            row
            for file, shape in meshed
            for row in meshing_rows(backend, shape, file, sizes["resolutions"], sizes["dense_max"])
        ]
    if "profile" in args.only:
        report["profile_decoder_call"] = decoder_profile(backend, shapes[0], n=sizes["profile_points"])
    if "colouring" in args.only:
        report["colouring"] = {
            "resolution": sizes["edit_resolution"],
            **colouring(backend, shapes[0], sizes["edit_resolution"]),
        }
    if "edits" in args.only:
        from splice_neural.samples import encode_sample

        edit_shapes = [("sample-chair", encode_sample(model))]
        edit_shapes += edit_targets(model, args.data, sizes["edit_shapes"])
        report["edit_to_mesh"] = {
            "resolution": sizes["edit_resolution"],
            "surface_band": SURFACE_BAND,
            "rows": [
                row
                for file, shape in edit_shapes
                for row in incremental_updates(backend, shape, file, sizes["edit_resolution"])
            ],
        }
    if "editor" in args.only:
        from splice_neural.samples import encode_sample

        editor_shapes = [("sample-chair", encode_sample(model))]
        editor_shapes += edit_targets(model, args.data, sizes["edit_shapes"])
        report["editor_release_to_mesh"] = {
            "resolution": sizes["edit_resolution"],
            "backend": f"{backend.name}_{getattr(backend, 'precision', 'fp32')}",
            "rows": [
                row
                for file, shape in editor_shapes
                for row in release_to_mesh(backend, shape, file, sizes["edit_resolution"], sizes["editor_repeats"])
            ],
        }
    print(json.dumps(report, indent=2))


def timed_alternately(variants: dict, run, repeats: int) -> tuple[dict, dict]:
    """Run ``run(name, variant)`` for every variant in turn, ``repeats`` rounds, so a
    machine whose speed drifts slows them alike. Returns ``{name: {"median_s", "queries"}}``
    (the result's ``grid_queries``) and ``{name: the last round's result}``."""
    seconds, results = {name: [] for name in variants}, {}
    for _ in range(repeats):
        for name, variant in variants.items():
            start = time.perf_counter()
            results[name] = run(name, variant)
            seconds[name].append(time.perf_counter() - start)
    summary = {
        name: {"median_s": round(float(np.median(s)), 3), "queries": int(results[name].grid_queries)}
        for name, s in seconds.items()
    }
    return summary, results


def edit_targets(model, data: str, names: list[str]) -> list[tuple[str, object]]:
    """The named real test chairs (``chair/test/<name>.npz``) that exist, encoded by ``model``."""
    from splice_neural.encoding import encode_file

    out = []
    for stem in names:
        path = Path(data) / "chair" / "test" / f"{stem}.npz"
        if path.is_file():
            out.append((path.name, encode_file(model, path)))
    return out


if __name__ == "__main__":
    main()
