"""Winding-number occupancy: our NumPy engine vs libigl's fast winding number.

For each mesh (real PartNet chairs from the shared data folder and a generated shape),
in the canonical frame, both engines compute the whole-shape winding-number occupancy
exactly as a training record does (:func:`splice_neural.data.occupancy.shape_occupancy`
with ``method="winding"``: soup repair, coarse-to-fine over the surface shell, points
near w = 0.5 recomputed strictly) at the cache's occupancy resolution. Reported per
mesh: seconds per engine (the fastest of ``--repeat`` runs, same process, one engine
after the other; the shared steps, surface sampling and the shell, included), their
ratio, and the agreement (fraction of grid cells with the same inside/outside answer).
Where they disagree, libigl's exact winding number (the plain sum over all triangles)
says which engine was right. Also the seconds of a whole record build per engine.

    OMP_NUM_THREADS=1 python benchmarks/winding.py [--data /work/shared/data] [--resolution 64] [--repeat 2]

Prints one JSON object. Needs libigl (``pip install libigl``). Compare ratios, not
absolute seconds, across runs: the machines are shared.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

from splice_neural.data.canonical import canonicalize, load_canonical
from splice_neural.data.cell_grid import OCCUPANCY_BOUNDS, grid_centers
from splice_neural.data.mesh_repair import drop_duplicate_faces, orient_consistently
from splice_neural.data.occupancy import shape_occupancy
from splice_neural.data.procedural import generate
from splice_neural.data.record_build import build_record
from splice_neural.data.segmented_mesh import SegmentedMesh
from splice_neural.data.winding_igl import igl_winding_numbers_exact

#: The real chairs measured: a small and a large PartNet mesh (faces 40 k and 89 k).
REAL_FILES = ("chair/train/partnet_173.npz", "chair/train/partnet_197.npz")
ENGINES = ("numpy", "igl")


def _meshes(data: Path) -> list[tuple[str, SegmentedMesh]]:
    meshes = [(name, load_canonical(data / name)) for name in REAL_FILES if (data / name).is_file()]
    return [*meshes, ("procedural/chair/000003", canonicalize(generate("chair", 3)))]


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _occupancy(mesh: SegmentedMesh, resolution: int, engine: str, repeat: int) -> tuple[np.ndarray, float, float]:
    """(G, G, G) occupancy, best wall seconds of ``repeat`` runs, CPU seconds of that run."""
    best = (np.inf, np.inf)
    for _ in range(repeat):
        start, cpu = time.perf_counter(), _cpu_seconds()
        occupancy, _ = shape_occupancy(mesh, OCCUPANCY_BOUNDS, resolution, method="winding", engine=engine)
        best = min(best, (time.perf_counter() - start, _cpu_seconds() - cpu))
    return occupancy, best[0], best[1]


def _record_seconds(mesh: SegmentedMesh, resolution: int, engine: str) -> float:
    start = time.perf_counter()
    build_record(mesh, occupancy_resolution=resolution, rng=np.random.default_rng(0), winding_engine=engine)
    return time.perf_counter() - start


def measure(name: str, mesh: SegmentedMesh, resolution: int, repeat: int) -> dict:
    """Seconds and agreement of both engines on one mesh."""
    grids, seconds, cpu = {}, {}, {}
    for engine in ENGINES:
        grids[engine], seconds[engine], cpu[engine] = _occupancy(mesh, resolution, engine, repeat)
    same = grids["numpy"] == grids["igl"]
    # Arbiter on the disagreeing cells: the exact winding number of the repaired soup.
    faces = orient_consistently(mesh.vertices, drop_duplicate_faces(mesh.vertices, mesh.faces))
    cells = np.argwhere(~same)
    centers = grid_centers(OCCUPANCY_BOUNDS, resolution)[tuple(cells.T)]
    truth = igl_winding_numbers_exact(mesh.vertices, faces, centers) >= 0.5
    right = {engine: int(np.sum(grids[engine][tuple(cells.T)] == truth)) for engine in ENGINES}
    records = {engine: round(_record_seconds(mesh, resolution, engine), 3) for engine in ENGINES}
    return {
        "mesh": name,
        "faces": len(mesh.faces),
        "parts": mesh.n_parts,
        "occupancy_seconds": {engine: round(seconds[engine], 3) for engine in ENGINES},
        "occupancy_cpu_seconds": {engine: round(cpu[engine], 3) for engine in ENGINES},
        "speedup_igl": round(seconds["numpy"] / seconds["igl"], 2),
        "agreement": float(np.mean(same)),
        "inside_cells": {engine: int(grids[engine].sum()) for engine in ENGINES},
        "disagreeing_cells": int(cells.shape[0]),
        "right_where_they_disagree": right,
        "record_seconds": records,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("/work/shared/data"), help="real data folder")
    parser.add_argument("--resolution", type=int, default=64, help="occupancy grid resolution (cache default 64)")
    parser.add_argument("--repeat", type=int, default=2, help="occupancy runs per engine; the fastest counts")
    args = parser.parse_args()

    rows = [measure(name, mesh, args.resolution, args.repeat) for name, mesh in _meshes(args.data)]
    print(
        json.dumps(
            {
                "benchmark": "winding-number occupancy, numpy engine vs libigl",
                "resolution": args.resolution,
                "repeat": args.repeat,
                "libigl": version("libigl"),
                "machine": platform.machine(),
                "shapes": rows,
                "min_agreement": min(r["agreement"] for r in rows),
                "mean_speedup_igl": round(float(np.mean([r["speedup_igl"] for r in rows])), 2),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
