"""Contact sheet of the real set in the canonical frame, coloured by part.

Run ``python -m splice_neural.data.real_sheet [--data /work/shared/data]
[--out docs/data/real_shapes.png] [--views three_quarter,front,side,top]``.
Each tile shows the file's 4096 labelled surface points after the same similarity
that :func:`~.canonical.load_canonical` applies to the mesh.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from splice_neural.data.canonical import apply_matrix, canonical_matrix, real_set_rotation
from splice_neural.data.load_npz import load_npz, read_npz_meta
from splice_neural.data.render import contact_sheet, render_points


def canonical_points(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points (N,3), part (N,), normals (N,3)) of a real-set file in the canonical frame."""
    mesh = load_npz(path)
    matrix = canonical_matrix(mesh, real_set_rotation(read_npz_meta(path), path))
    with np.load(path, allow_pickle=False) as data:
        points, part, normals = data["points"], data["part"], data["normals"]
    return apply_matrix(points, matrix), part, normals @ matrix[:3, :3].T


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", default="/work/shared/data")
    parser.add_argument("--out", default="docs/data/real_shapes.png")
    parser.add_argument("--views", default="three_quarter")
    parser.add_argument("--size", type=int, default=150)
    parser.add_argument("--columns", type=int, default=15)
    parser.add_argument("--only", default="", help="comma-separated categories")
    args = parser.parse_args(argv)

    root = Path(args.data)
    with open(root / "index.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    rows.sort(key=lambda r: (r["category"], r["source"], int(r["orig_id"])))
    if args.only:
        rows = [r for r in rows if r["category"] in args.only.split(",")]
    views = args.views.split(",")
    tiles = []
    for row in rows:
        points, part, normals = canonical_points(root / row["file"])
        for view in views:
            title = f"{row['category']} {row['source']} {row['orig_id']}"
            title += f" {view}" if len(views) > 1 else ""
            tiles.append(render_points(points, part, normals, view, args.size, title=title))
    columns = args.columns if len(views) == 1 else len(views) * max(1, args.columns // len(views))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    contact_sheet(tiles, columns).save(out)
    print(f"wrote {out} ({len(rows)} shapes)")


if __name__ == "__main__":
    main()
