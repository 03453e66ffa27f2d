"""How often do the two inside/outside methods disagree on the real set?

Run ``python -m splice_neural.data.occupancy_agreement [--data /work/shared/data]
[--resolution 64] [--limit N] [--json out.json]``.

For every shape (canonical frame, grid over ``OCCUPANCY_BOUNDS``) it computes

* winding: generalized winding number at voxel centres >= 0.5;
* flood: surface voxels + everything the outside cannot reach (flood fill);

and reports, per shape and pooled by source, the fraction of *all* voxels where they
disagree, the fraction among voxels the surface does not pass through ("off-shell",
where both methods make a genuine volumetric decision), and the disagreement relative
to the occupied volume (|xor| / |union|).
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np

from splice_neural.data.canonical import load_canonical
from splice_neural.data.cell_grid import OCCUPANCY_BOUNDS, voxel_size
from splice_neural.data.occupancy import winding_occupancy
from splice_neural.data.voxelize import fill_from_outside, sample_triangles_dense, surface_voxels


def compare_methods(path: Path, resolution: int, full: bool = False) -> dict[str, float]:
    """Agreement numbers for one real-set file (see module docstring).

    ``full`` evaluates the winding number at every voxel centre; otherwise coarse-to-fine
    (every other voxel, then every voxel within 2 voxels of the surface or where the
    interpolated w is within 0.25 of 0.5). Either way each voxel's winding decision
    comes from w alone; the flood fill result is never used by the winding method.
    """
    mesh = load_canonical(path)
    t0 = time.perf_counter()
    spacing = float(voxel_size(OCCUPANCY_BOUNDS, resolution).min()) / 3.0
    points, _ = sample_triangles_dense(mesh.vertices, mesh.faces, spacing)
    shell = surface_voxels(points, OCCUPANCY_BOUNDS, resolution)
    flood = fill_from_outside(shell)
    t1 = time.perf_counter()
    wind, _ = winding_occupancy(
        mesh.vertices,
        mesh.faces,
        OCCUPANCY_BOUNDS,
        resolution,
        shell=None if full else shell,
        skip_shell=False,
    )
    t2 = time.perf_counter()
    diff = flood != wind
    off = ~shell
    union = flood | wind
    return {
        "faces": int(len(mesh.faces)),
        "disagree_all": float(diff.mean()),
        "disagree_offshell": float(diff[off].mean()),
        "disagree_rel_volume": float(diff.sum() / max(union.sum(), 1)),
        "offshell_flood_only": float((flood & ~wind & off).mean()),
        "offshell_winding_only": float((wind & ~flood & off).mean()),
        "occupied_flood": float(flood.mean()),
        "occupied_winding": float(wind.mean()),
        "seconds_flood": t1 - t0,
        "seconds_winding": t2 - t1,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", default="/work/shared/data")
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--limit", type=int, default=0, help="only the first N shapes")
    parser.add_argument("--json", default="", help="write per-shape results here")
    parser.add_argument("--full", action="store_true", help="evaluate the winding number at every voxel (slow)")
    args = parser.parse_args(argv)

    root = Path(args.data)
    with open(root / "index.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    if args.limit:
        rows = rows[: args.limit]
    results = []
    for k, row in enumerate(rows):
        r = compare_methods(root / row["file"], args.resolution, args.full)
        r.update(file=row["file"], source=row["source"], category=row["category"])
        results.append(r)
        print(
            f"[{k + 1}/{len(rows)}] {row['file']:36s} all {r['disagree_all']:.5f} "
            f"off-shell {r['disagree_offshell']:.5f} rel-vol {r['disagree_rel_volume']:.4f} "
            f"(flood-only {r['offshell_flood_only']:.5f}, winding-only "
            f"{r['offshell_winding_only']:.5f}) {r['seconds_winding']:.1f}s",
            flush=True,
        )
    print(f"\nresolution {args.resolution}^3, {len(results)} shapes")
    for source in sorted({r["source"] for r in results}) + ["all"]:
        sel = [r for r in results if source in ("all", r["source"])]
        mean = {
            k: float(np.mean([r[k] for r in sel]))
            for k in ("disagree_all", "disagree_offshell", "disagree_rel_volume", "seconds_flood", "seconds_winding")
        }
        worst = max(sel, key=lambda r: r["disagree_all"])
        print(
            f"{source:8s} n={len(sel):3d}  mean disagreement: all voxels {mean['disagree_all']:.5f}"
            f", off-shell {mean['disagree_offshell']:.5f}, relative to occupied volume "
            f"{mean['disagree_rel_volume']:.4f};  worst {worst['file']} "
            f"({worst['disagree_all']:.5f});  sec/shape flood {mean['seconds_flood']:.2f} "
            f"winding {mean['seconds_winding']:.2f}"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
