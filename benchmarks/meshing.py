"""Decoding speed on the shipped checkpoint and real test shapes, printed as one JSON object.

Measured in one run, so every comparison shares the machine's state:

* seconds and field queries per mesh, dense vs coarse-to-fine, at each resolution, and
  the IoU of the two inside-voxel sets (must be ≥ 0.995);
* decoder points/second: eager vs TorchScript, fp32 vs bf16 autocast;
* the same machine's fp32 and bf16 matrix-multiply rate (4096² GEMM), and the decoder's
  achieved FLOP rate as a fraction of it (FLOPs counted with torch's FlopCounterMode);
* where one decoder call spends its time (torch profiler, top operators), and the
  stages of a 64³ mesh (grid sampling, marching cubes, colouring);
* colouring faces from grid labels vs querying face centroids: agreement and time;
* edit-to-mesh updates at 64³: move / rotate / scale of the smallest and the largest
  part, full re-decode vs incremental (only the stale region re-evaluated), with the
  incremental result's error against the full re-decode.

    python benchmarks/meshing.py [--shapes 2] [--resolutions 64 128] [--dense-max 128]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.meshing.mesh import sample_grid
from splice_neural.metrics.iou import iou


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


def points_per_second(backend, shape, n: int = 65536) -> float:
    embedding = backend.embed(shape)
    points = np.random.default_rng(0).uniform(-0.55, 0.55, (n, 3)).astype(np.float32)
    backend.occupancy(embedding, points[:4096])
    start = time.perf_counter()
    backend.occupancy(embedding, points)
    return n / (time.perf_counter() - start)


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
            stale = edit_stale_region(before.grid.spec, shape, after)
            both = update.grid.evaluated & full.grid.evaluated & ~stale
            a, b = full.grid.volume > 0, update.grid.volume > 0
            rows.append({
                "part": which, "label": shape.parts[index].label, "op": op,
                "full_seconds": round(t_full, 3), "full_queries": int(full.grid_queries),
                "update_seconds": round(t_update, 3), "update_queries": int(update.grid_queries),
                "stale_fraction": round(float(stale.mean()), 4),
                "max_abs_logit_error_outside_stale": round(
                    float(np.abs(update.grid.volume - full.grid.volume)[both].max(initial=0.0)), 4),
                "sign_flips": int((a != b).sum()),
                "iou_update_vs_full": round(iou(a, b), 5),
            })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="../shared/data", help="real data folder (test split is used)")
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--shapes", type=int, default=2, help="real test shapes to mesh")
    parser.add_argument("--resolutions", type=int, nargs="+", default=[64, 128, 256])
    parser.add_argument("--dense-max", type=int, default=128, help="largest resolution meshed densely too")
    args = parser.parse_args()

    from splice_neural.encoding import encode_file

    model = load_model(args.checkpoint)
    files = sorted(Path(args.data).glob("chair/test/*.npz"))[: args.shapes]
    shapes = [encode_file(model, f) for f in files]
    report: dict = {"threads": torch.get_num_threads(), "shapes": [f.name for f in files]}
    report["matmul_gflops"] = {
        "fp32": round(matmul_rate(torch.float32), 1),
        "bf16": round(matmul_rate(torch.bfloat16), 1),
    }

    throughput = {}
    for name in ("eager", "torchscript"):
        for bf16 in (False, True):
            backend = make_backend(name, model=model, device="cpu", autocast_bf16=bf16)
            throughput[f"{name}_{'bf16' if bf16 else 'fp32'}"] = round(points_per_second(backend, shapes[0]))
    report["points_per_second"] = throughput
    flops = decoder_flops_per_point(make_backend("eager", model=model, device="cpu"), shapes[0])
    report["decoder_flops_per_point"] = round(flops)
    report["fraction_of_peak"] = {
        "eager_fp32": round(throughput["eager_fp32"] * flops / 1e9 / report["matmul_gflops"]["fp32"], 3),
        "eager_bf16": round(throughput["eager_bf16"] * flops / 1e9 / report["matmul_gflops"]["bf16"], 3),
    }

    fastest = max(throughput, key=throughput.get)
    name, precision = fastest.rsplit("_", 1)
    backend = make_backend(name, model=model, device="cpu", autocast_bf16=precision == "bf16")
    meshing = []
    for shape, file in zip(shapes, files, strict=True):
        field = backend.field(shape, with_attention=False)
        for resolution in args.resolutions:
            row = {"shape": file.name, "resolution": resolution, "backend": fastest}
            grids = {}
            for method in ("coarse_to_fine", "dense"):
                if method == "dense" and resolution > args.dense_max:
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
            decode_mesh(shape, backend, resolution=resolution)
            row["mesh_seconds_with_colours"] = round(time.perf_counter() - start, 3)
            meshing.append(row)
    report["meshing"] = meshing

    report["profile_decoder_call"] = decoder_profile(backend, shapes[0])
    report["colouring_64"] = colouring(backend, shapes[0])
    report["edit_to_mesh_64"] = incremental_updates(backend, shapes[0])
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
