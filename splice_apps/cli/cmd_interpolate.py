"""``splice interpolate A B``: the shapes between two shapes, and a strip picture of them."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from splice_apps.cli.arguments import add_precision_option, resolution
from splice_core.editor import Editor
from splice_core.interpolation import interpolation_steps, match_parts_by_label
from splice_core.shape import PartShape

#: Name of the strip picture written beside the shapes.
STRIP_NAME = "strip.png"
#: Defaults that keep a strip of nine frames to seconds with the bundled network.
DEFAULT_RESOLUTION = 64
DEFAULT_FRAME_SIZE = 160


def register(subparsers: argparse._SubParsersAction) -> None:
    command = subparsers.add_parser(
        "interpolate",
        help="write the shapes between two shapes (parts matched by label) and a strip picture",
        description="Interpolate the codes and poses of parts with matching labels from shape A (t=0) to "
        "shape B (t=1); parts without a partner fade at t=0.5. Writes steps+1 shape files and strip.png.",
    )
    command.add_argument("first", type=Path, help="shape or session file at t=0")
    command.add_argument("second", type=Path, help="shape or session file at t=1")
    command.add_argument("--out", type=Path, required=True, help="folder for step-KK.shape.npz and strip.png")
    command.add_argument("--steps", type=int, default=8, help="intervals between A and B (default 8: 9 shapes)")
    command.add_argument("--no-picture", dest="picture", action="store_false", help="write the shapes only")
    command.add_argument("--size", type=int, default=DEFAULT_FRAME_SIZE, help="pixels per frame of the strip")
    command.add_argument("--resolution", type=resolution, default=DEFAULT_RESOLUTION, help="grid cells per axis")
    command.add_argument("--method", choices=("coarse_to_fine", "dense"), default="coarse_to_fine")
    command.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help="checkpoint folder, or a bundled one by name: default, fast (default: default)",
    )
    command.add_argument("--backend", default="eager", help="decoder backend: eager | torchscript | onnx | proxy | ...")
    command.add_argument("--device", default=None, help="cpu | cuda (default: CUDA when available)")
    add_precision_option(command)
    command.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    first, second = Editor.open(args.first).shape, Editor.open(args.second).shape
    shapes = interpolation_steps(first, second, args.steps)
    meshes = _decode_all(shapes, args) if args.picture else None  # before writing: a failure leaves no files
    args.out.mkdir(parents=True, exist_ok=True)
    digits = max(2, len(str(args.steps)))
    written = []
    for k, shape in enumerate(shapes):
        path = args.out / f"step-{k:0{digits}d}.shape.npz"
        Editor(shape).save_shape(path)
        written.append(str(path))
    picture = None
    if meshes is not None:
        from splice_neural.render import render_strip_png

        labels = [f"t={k / args.steps:.2f}" for k in range(len(shapes))]
        picture = str(render_strip_png(meshes, args.out / STRIP_NAME, size=(args.size, args.size), labels=labels))
    matching = match_parts_by_label(first, second)
    report = {
        "shapes": written,
        "picture": picture,
        "matched_parts": len(matching.pairs),
        "fading_parts": len(matching.only_a) + len(matching.only_b),
    }
    print(json.dumps(report))
    return 0


def _decode_all(shapes: list[PartShape], args: argparse.Namespace) -> list:
    from splice_neural.decoding import decode_mesh, make_backend

    if args.size < 1:
        raise ValueError(f"--size: expected a positive number of pixels, got {args.size}")
    backend = make_backend(args.backend, checkpoint=args.checkpoint, device=args.device, precision=args.precision)
    return [
        decode_mesh(
            shape, backend, resolution=args.resolution, method=args.method, progress=True, follow_shape=True
        ).mesh
        for shape in shapes
    ]
