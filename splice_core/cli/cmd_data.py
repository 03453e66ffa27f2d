"""``splice data ...`` commands. The main CLI calls :func:`register` with its subparsers.

``splice data prepare --real /work/shared/data --procedural 100 --out cache/data``
preprocesses the real set (its own train/test split) and 100 procedural shapes per
category (train) into training records.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``data`` command group (``data prepare``) to ``subparsers``."""
    data = subparsers.add_parser("data", help="prepare and inspect training data")
    commands = data.add_subparsers(dest="data_command", metavar="COMMAND")
    commands.required = True

    prepare = commands.add_parser(
        "prepare",
        help="preprocess shapes into a cached training-record folder (resumable)",
        description="Preprocess the real set and/or procedural shapes into training "
        "records with a manifest.json. Re-running skips shapes already done.",
    )
    prepare.add_argument("--real", type=Path, default=None, metavar="DIR",
                         help="real data folder with index.csv (e.g. /work/shared/data)")
    prepare.add_argument("--procedural", type=int, default=0, metavar="N",
                         help="procedural shapes per category (default 0)")
    prepare.add_argument("--out", type=Path, required=True, metavar="DIR",
                         help="output dataset folder")
    prepare.add_argument("--voxel-res", type=int, default=32, metavar="R",
                         help="per-part encoder voxel resolution (default 32, up to 256)")
    prepare.add_argument("--occ-res", type=int, default=64, metavar="G",
                         help="per-part occupancy grid resolution (default 64)")
    prepare.add_argument("--n-surface", type=int, default=8192,
                         help="surface samples per shape (default 8192)")
    prepare.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    prepare.add_argument("--method", choices=("auto", "winding", "flood"), default="auto",
                         help="inside/outside method (default auto: flood fill for closed "
                         "meshes, winding number otherwise)")
    prepare.add_argument("--workers", type=int, default=1, help="processes building records in parallel (default 1)")
    prepare.add_argument("--quiet", action="store_true", help="no progress bar")
    prepare.set_defaults(func=run_prepare)


def run_prepare(args: argparse.Namespace) -> int:
    """Handler of ``data prepare``; returns the process exit code."""
    from splice_core.data.errors import ShapeDataError
    from splice_core.data.prepare import prepare_dataset
    from splice_core.data.sources import procedural_items, real_items

    try:
        items = []
        if args.real is not None:
            items += real_items(args.real)
        if args.procedural:
            items += procedural_items(args.procedural, seed=args.seed)
        if not items:
            print("nothing to prepare: give --real DIR and/or --procedural N")
            return 2
        manifest = prepare_dataset(
            items, args.out, voxel_resolution=args.voxel_res,
            occupancy_resolution=args.occ_res, n_surface=args.n_surface, seed=args.seed,
            method=args.method, progress=not args.quiet, workers=args.workers,
        )
    except ShapeDataError as exc:
        print(f"error: {exc}")
        return 1
    shapes = manifest["shapes"]
    splits = {s: sum(e["split"] == s for e in shapes) for s in ("train", "test")}
    print(f"{len(shapes)} shapes in {args.out} (train {splits['train']}, test "
          f"{splits['test']}); {len(manifest['failed'])} failed")
    return 0
