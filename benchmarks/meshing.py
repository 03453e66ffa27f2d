"""Decoding speed on the shipped checkpoint and real test shapes, printed as one JSON object.

Measured in one run, so every comparison shares the machine's state:

* seconds and field queries per mesh, dense vs coarse-to-fine, at each resolution, and
  the IoU of the two inside-voxel sets (must be ≥ 0.995);
* decoder points/second: eager / TorchScript / ONNX Runtime × fp32 / bf16 (bf16 is
  torch's CPU autocast; ONNX Runtime runs fp32 only, so its bf16 entry says why it is
  missing), each backend at ``torch.get_num_threads()`` threads;
* the same machine's fp32 and bf16 matrix-multiply rate (4096² GEMM), and each decoder
  variant's achieved FLOP rate as a fraction of the peak of its precision (FLOPs
  counted with torch's FlopCounterMode on the eager decoder);
* where one decoder call spends its time (torch profiler, top operators), and the
  stages of a 64³ mesh (grid sampling, marching cubes, colouring);
* colouring faces from grid labels vs querying face centroids: agreement and time;
* edit-to-mesh updates at 64³: move / rotate / scale of the smallest and the largest
  part, full re-decode vs incremental (only the stale region re-evaluated), with the
  incremental result's error against the full re-decode.

The ``mesh_*`` numbers go through ``decode_mesh(follow_shape=True)`` as the CLI does (the
decoding box, grown around parts that left it); each row says which grid was used.

    python benchmarks/meshing.py [--shapes 2] [--resolutions 64 128] [--dense-max 128]
    python benchmarks/meshing.py --quick   # a small end-to-end run that checks the script works

Timings are only meaningful on a quiet machine; ``--quick`` numbers are not results.
Without the real data folder the bundled sample shapes are used (``shapes`` says so).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from splice_core.errors import InvalidValueError, MissingDependencyError
from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.meshing.mesh import sample_grid
from splice_neural.metrics.iou import iou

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


def throughput(model, shape, n: int, flops: float, peaks: dict) -> tuple[dict, dict, dict]:
    """Points/s, fraction of the precision's matmul peak, and skipped variants, per ``backend_precision``."""
    rates, fractions, skipped = {}, {}, {}
    for name in BACKENDS:
        for precision in PRECISIONS:
            key = f"{name}_{precision}"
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


def incremental_updates(backend, shape, resolution: int = 64) -> list[dict]:
    """Edit-to-mesh after move / rotate / scale: full re-decode vs incremental update."""
    from splice_core.editor import Editor
    from splice_neural.meshing.incremental import edit_stale_region

    volumes = [float(np.prod(p.g.radii)) for p in shape.parts]
    picks = {"smallest": int(np.argmin(volumes)), "largest": int(np.argmax(volumes))}
    edits = {
        "move": {"offset": (0.06, 0.0, 0.04)},
        "rotate": {"axis": (0, 1, 0), "degrees": 20.0},
        "scale": {"factors": 1.2},
    }
    rows = []
    for which, index in picks.items():
        for op, params in edits.items():
            editor = Editor(shape)
            before = decode_mesh(editor.shape, backend, resolution=resolution)
            editor.apply(op, parts=index, **params)
            after = editor.shape
            start = time.perf_counter()
            full = decode_mesh(after, backend, resolution=resolution)
            t_full = time.perf_counter() - start
            start = time.perf_counter()
            update = decode_mesh(after, backend, resolution=resolution, previous=before, previous_shape=shape)
            t_update = time.perf_counter() - start
            # On the edited shape's grid: an edit that grows it is re-decoded in full anyway.
            stale = edit_stale_region(full.grid.spec, shape, after)
            both = update.grid.evaluated & full.grid.evaluated & ~stale
            a, b = full.grid.volume > 0, update.grid.volume > 0
            rows.append(
                {
                    "part": which,
                    "label": shape.parts[index].label,
                    "op": op,
                    "full_seconds": round(t_full, 3),
                    "full_queries": int(full.grid_queries),
                    "update_seconds": round(t_update, 3),
                    "update_queries": int(update.grid_queries),
                    "stale_fraction": round(float(stale.mean()), 4),
                    "max_abs_logit_error_outside_stale": round(
                        float(np.abs(update.grid.volume - full.grid.volume)[both].max(initial=0.0)), 4
                    ),
                    "sign_flips": int((a != b).sum()),
                    "iou_update_vs_full": round(iou(a, b), 5),
                    "grid_grew": not np.array_equal(before.grid.spec.bounds, full.grid.spec.bounds),
                }
            )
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
    }
    if args.quick:
        sizes.update(QUICK)

    model = load_model(args.checkpoint)
    shapes, names = load_shapes(model, args.data, sizes["shapes"])
    report: dict = {"threads": torch.get_num_threads(), "shapes": names, "quick": args.quick}
    report["matmul_gflops"] = {
        "fp32": round(matmul_rate(torch.float32, sizes["matmul_size"]), 1),
        "bf16": round(matmul_rate(torch.bfloat16, sizes["matmul_size"]), 1),
    }
    flops = decoder_flops_per_point(make_backend("eager", model=model, device="cpu"), shapes[0])
    report["decoder_flops_per_point"] = round(flops)
    rates, fractions, skipped = throughput(model, shapes[0], sizes["throughput_points"], flops, report["matmul_gflops"])
    report["points_per_second"] = rates
    report["fraction_of_peak"] = fractions
    report["variants_not_run"] = skipped
    report["auto_precision_here"] = make_backend("eager", model=model, device="cpu", precision="auto").precision

    fastest = max(rates, key=rates.get)
    name, precision = fastest.rsplit("_", 1)
    backend = make_backend(name, model=model, device="cpu", precision=precision)
    meshing = []
    for shape, file in zip(shapes, names, strict=True):
        field = backend.field(shape, with_attention=False)
        for resolution in sizes["resolutions"]:
            row = {"shape": file, "resolution": resolution, "backend": fastest}
            grids = {}
            for method in ("coarse_to_fine", "dense"):
                if method == "dense" and resolution > sizes["dense_max"]:
                    continue
                start = time.perf_counter()
                grid = sample_grid(field, resolution, method=method)
                row[f"{method}_seconds"] = round(time.perf_counter() - start, 3)
                row[f"{method}_queries"] = int(grid.queries)
                grids[method] = grid.volume > 0
            if "dense" in grids:
                a, b = grids["dense"], grids["coarse_to_fine"]
                row["iou_c2f_vs_dense"] = round(iou(a, b), 5)
            start = time.perf_counter()
            mesh = decode_mesh(shape, backend, resolution=resolution, follow_shape=True)
            row["mesh_seconds_with_colours"] = round(time.perf_counter() - start, 3)
            row["mesh_queries"] = int(mesh.queries)
            row["mesh_grid_cells_per_axis"] = int(mesh.grid.spec.resolution)
            row["mesh_grid_bounds"] = np.round(mesh.grid.spec.bounds, 4).tolist()
            meshing.append(row)
    report["meshing"] = meshing

    report["profile_decoder_call"] = decoder_profile(backend, shapes[0], n=sizes["profile_points"])
    report["colouring"] = {
        "resolution": sizes["edit_resolution"],
        **colouring(backend, shapes[0], sizes["edit_resolution"]),
    }
    report["edit_to_mesh"] = {
        "resolution": sizes["edit_resolution"],
        "rows": incremental_updates(backend, shapes[0], sizes["edit_resolution"]),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
