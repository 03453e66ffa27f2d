"""Dense vs coarse-to-fine meshing on an analytic chair (seat, 4 thin legs, slatted back).

Prints one JSON object: per resolution, seconds and field queries for both methods,
their ratio, the IoU of the two inside-voxel sets, connected-component counts, and
what the query counts would cost with a decoder of a given throughput (measured on this machine in
December: the paper code's decoder ran at ~53 k points/s). Both methods run in the
same process, one after the other, so their times are comparable; the machines are
shared, so compare ratios, not absolute seconds, across runs.

    python benchmarks/meshing_analytic.py [--resolutions 64 128 256] [--decoder-rate 53000]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy import ndimage

from splice_neural.meshing.analytic import chair_field
from splice_neural.meshing.corner_grid import DEFAULT_BOUNDS
from splice_neural.meshing.mesh import sample_grid
from splice_neural.meshing.surface import extract_surface


def _run(field, resolution: int, method: str) -> tuple[dict, np.ndarray]:
    start = time.perf_counter()
    grid = sample_grid(field, resolution, method=method)
    sampled = time.perf_counter()
    mesh = extract_surface(grid)
    end = time.perf_counter()
    inside = grid.volume > 0
    return {
        "seconds_grid": round(sampled - start, 3),
        "seconds_surface": round(end - sampled, 3),
        "queries": int(grid.queries),
        "components": int(ndimage.label(inside)[1]),
        "faces": len(mesh.faces),
        "watertight": bool(mesh.is_watertight),
    }, inside


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolutions", type=int, nargs="+", default=[64, 128, 256])
    parser.add_argument("--decoder-rate", type=float, default=53_000.0, help="points/s")
    args = parser.parse_args()

    extent = DEFAULT_BOUNDS[1] - DEFAULT_BOUNDS[0]
    field = chair_field(width=extent / 128)  # one logit per 128-grid voxel
    probe = np.random.default_rng(0).uniform(-0.55, 0.55, size=(65536, 3)).astype(np.float32)
    start = time.perf_counter()
    field(probe)
    field_rate = len(probe) / (time.perf_counter() - start)

    results = []
    for resolution in args.resolutions:
        dense, dense_inside = _run(field, resolution, "dense")
        fine, fine_inside = _run(field, resolution, "coarse_to_fine")
        union = np.count_nonzero(dense_inside | fine_inside)
        results.append(
            {
                "resolution": resolution,
                "dense": dense,
                "coarse_to_fine": fine,
                "query_ratio": round(fine["queries"] / dense["queries"], 4),
                "speedup_grid": round(dense["seconds_grid"] / max(fine["seconds_grid"], 1e-9), 2),
                "iou": np.count_nonzero(dense_inside & fine_inside) / max(union, 1),
                "decoder_seconds_projected": {
                    "dense": round(dense["queries"] / args.decoder_rate, 1),
                    "coarse_to_fine": round(fine["queries"] / args.decoder_rate, 1),
                },
            }
        )
    print(
        json.dumps(
            {
                "benchmark": "meshing_analytic",
                "field": "chair_field(width=1.1/128): seat, 4 legs r=1.5 voxels@128, 3 slats",
                "coarse_resolution": 32,
                "band": 4.0,
                "analytic_field_points_per_s": round(field_rate),
                "decoder_rate_points_per_s": args.decoder_rate,
                "results": results,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
