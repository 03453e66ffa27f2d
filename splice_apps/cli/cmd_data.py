"""``splice data ...`` commands. The main CLI calls :func:`register` with its subparsers.

``splice data prepare --real /work/shared/data --procedural 100 --out cache/data``
preprocesses the real set (its own train/test split) and 100 procedural shapes per
category (train) into training records; ``splice data prepare --meshes DIR --out
cache/mine`` does the same for a folder of the user's own segmented GLB/OBJ files;
``splice data encode cache/data --out set.npz`` encodes them with a checkpoint for
diffusion training.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from splice_apps.cli.cmd_mesh import add_segment_options
from splice_neural.data.mesh_folder import DEFAULT_TEST_FRACTION
from splice_neural.data.winding_igl import WINDING_ENGINES

# First seed of procedural test shapes; training seeds count up from --seed (0).
PROCEDURAL_TEST_SEED = 100_000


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
    prepare.add_argument(
        "--real",
        type=Path,
        default=None,
        metavar="DIR",
        help="real data folder with index.csv (e.g. /work/shared/data)",
    )
    meshes = prepare.add_argument_group(
        "your own meshes",
        "a folder of segmented .glb/.gltf/.obj files, read as `splice import` reads them "
        "(parts from OBJ groups/objects and GLB nodes, labels from their names)",
    )
    meshes.add_argument("--meshes", type=Path, default=None, metavar="DIR", help="folder of mesh files")
    meshes.add_argument(
        "--category",
        default=None,
        metavar="NAME",
        help="category of every file (default: the name of the subfolder a file is in)",
    )
    split = meshes.add_mutually_exclusive_group()
    split.add_argument(
        "--test-fraction",
        type=float,
        default=None,
        metavar="F",
        help=f"share of each category held out for testing, chosen by a hash seeded with --seed "
        f"(default {DEFAULT_TEST_FRACTION:g})",
    )
    split.add_argument(
        "--test-list",
        type=Path,
        default=None,
        metavar="FILE",
        help="text file naming the test files, one stem (or subfolder/stem) per line; the rest train",
    )
    add_segment_options(meshes)
    prepare.add_argument(
        "--procedural", type=int, default=0, metavar="N", help="procedural training shapes per category (default 0)"
    )
    prepare.add_argument(
        "--procedural-test",
        type=int,
        default=0,
        metavar="N",
        help="procedural test shapes per category, seeds from "
        f"{PROCEDURAL_TEST_SEED} so they never overlap the training seeds (default 0)",
    )
    prepare.add_argument("--out", type=Path, required=True, metavar="DIR", help="output dataset folder")
    prepare.add_argument(
        "--voxel-res",
        type=int,
        default=32,
        metavar="R",
        help="per-part encoder voxel resolution (default 32, up to 256)",
    )
    prepare.add_argument(
        "--occ-res", type=int, default=64, metavar="G", help="per-part occupancy grid resolution (default 64)"
    )
    prepare.add_argument("--n-surface", type=int, default=8192, help="surface samples per shape (default 8192)")
    prepare.add_argument(
        "--seed", type=int, default=0, help="base seed (default 0); also seeds the --test-fraction split"
    )
    prepare.add_argument(
        "--method",
        choices=("auto", "winding", "flood"),
        default="auto",
        help="inside/outside method (default auto: flood fill for closed meshes, winding number otherwise)",
    )
    prepare.add_argument(
        "--winding-engine",
        choices=WINDING_ENGINES,
        default="auto",
        help="winding-number implementation (default auto: libigl when installed, else our NumPy one; "
        "both give the same records, libigl faster)",
    )
    prepare.add_argument("--workers", type=int, default=1, help="processes building records in parallel (default 1)")
    prepare.add_argument(
        "--distance-grids",
        action="store_true",
        help="also store per-part signed distance grids: sub-voxel targets for training "
        '(train with {"subvoxel_targets": true})',
    )
    prepare.add_argument("--quiet", action="store_true", help="no progress bar")
    prepare.set_defaults(func=run_prepare)

    encode = commands.add_parser(
        "encode",
        help="encode prepared datasets into one shape-set file (the diffusion model's training data)",
        description="Encode every record of one or more prepared dataset folders with a SPLICE "
        "checkpoint into a shape-set file that `splice diffusion-train --data` reads.",
    )
    encode.add_argument("datasets", type=Path, nargs="+", metavar="DIR", help="prepared dataset folders")
    encode.add_argument("--out", type=Path, required=True, metavar="FILE", help="output shape-set file (.npz)")
    encode.add_argument(
        "--split",
        choices=("train", "test", "all"),
        default="train",
        help="which split to encode (default train: never diffuse on the test split)",
    )
    encode.add_argument(
        "--sources",
        nargs="+",
        default=None,
        metavar="SOURCE",
        help="only records of these sources (e.g. partnet psb procedural)",
    )
    encode.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help="SPLICE checkpoint folder, or a bundled one by name: default, fast (default: default)",
    )
    encode.add_argument("--quiet", action="store_true", help="no progress bar")
    encode.set_defaults(func=run_encode)


def run_prepare(args: argparse.Namespace) -> int:
    """Handler of ``data prepare``; returns the process exit code."""
    from splice_core.errors import SpliceError
    from splice_neural.data.prepare import prepare_dataset
    from splice_neural.data.sources import procedural_items, real_items

    try:
        items = []
        if args.real is not None:
            items += real_items(args.real)
        if args.meshes is not None:
            items += _mesh_items(args)
        elif args.category is not None or args.test_fraction is not None or args.test_list is not None:
            print("error: --category, --test-fraction and --test-list go with --meshes DIR")
            return 2
        if args.procedural:
            items += procedural_items(args.procedural, seed=args.seed)
        if args.procedural_test:
            items += procedural_items(args.procedural_test, seed=PROCEDURAL_TEST_SEED, split="test")
        if not items:
            print("nothing to prepare: give --real DIR, --meshes DIR and/or --procedural N / --procedural-test N")
            return 2
        manifest = prepare_dataset(
            items,
            args.out,
            voxel_resolution=args.voxel_res,
            occupancy_resolution=args.occ_res,
            n_surface=args.n_surface,
            seed=args.seed,
            method=args.method,
            progress=not args.quiet,
            workers=args.workers,
            distance_grids=args.distance_grids,
            winding_engine=args.winding_engine,
        )
    except SpliceError as exc:  # ShapeDataError, or libigl asked for and missing
        print(f"error: {exc}")
        return 1
    shapes = manifest["shapes"]
    splits = {s: sum(e["split"] == s for e in shapes) for s in ("train", "test")}
    print(
        f"{len(shapes)} shapes in {args.out} (train {splits['train']}, test "
        f"{splits['test']}); {len(manifest['failed'])} failed"
    )
    return 0


def _mesh_items(args: argparse.Namespace) -> list:
    """The ``--meshes`` folder's shapes with the split the options ask for."""
    from splice_neural.data.mesh_folder import mesh_folder_items, read_test_list

    return mesh_folder_items(
        args.meshes,
        category=args.category,
        test_fraction=DEFAULT_TEST_FRACTION if args.test_fraction is None else args.test_fraction,
        test_list=None if args.test_list is None else read_test_list(args.test_list),
        seed=args.seed,
        segment=args.segment,
        split_components=args.split_components,
        min_piece_fraction=args.min_piece,
    )


def run_encode(args: argparse.Namespace) -> int:
    """Handler of ``data encode``; returns the process exit code."""
    import torch

    from splice_core.errors import SpliceError
    from splice_neural.data.errors import ShapeDataError
    from splice_neural.data.record_dataset import RecordDataset
    from splice_neural.decoding import load_model
    from splice_neural.diffusion.encode import encode_training_set
    from splice_neural.diffusion.shape_set import save_shape_set

    try:
        model = load_model(args.checkpoint)
        shapes = []
        split = None if args.split == "all" else args.split
        for folder in args.datasets:
            dataset = RecordDataset(folder, split=split, sources=args.sources)
            with torch.inference_mode():
                shapes += encode_training_set(model, dataset, progress=not args.quiet)
        if not shapes:
            print(f"error: no {args.split} shapes in {', '.join(map(str, args.datasets))}")
            return 1
        save_shape_set(shapes, args.out)
    except (ShapeDataError, SpliceError) as exc:
        print(f"error: {exc}")
        return 1
    parts = sum(len(shape) for shape in shapes)
    print(f"{len(shapes)} shapes ({parts} parts) -> {args.out}")
    return 0
