"""Commands that go through the network: ``import``/``encode``, ``decode``/``export``, ``render``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from splice_apps.cli.arguments import add_precision_option, resolution
from splice_core.editor import Editor
from splice_neural.fit_budget import DEFAULT_FIT_SECONDS
from splice_neural.fit_verdict import fit_verdict


def _add_model_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help="checkpoint folder, or a bundled one by name: default, fast (default: default)",
    )
    parser.add_argument(
        "--backend", default="eager", help="decoder backend: eager | torchscript | onnx | proxy | a plugin's"
    )
    parser.add_argument("--device", default=None, help="cpu | cuda (default: CUDA when available)")


def _add_mesh_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--resolution", type=resolution, default=128, help="grid cells per axis (64, 128, 256)")
    parser.add_argument("--method", choices=("coarse_to_fine", "dense"), default="coarse_to_fine")
    add_precision_option(parser)


def add_segment_options(parser: argparse._ActionsContainer) -> None:
    """``--segment``, ``--split-components`` and ``--min-piece`` (``import`` and ``data prepare --meshes``)."""
    from splice_neural.data.components import MIN_PIECE_FRACTION
    from splice_neural.data.import_mesh import SEGMENT_METHODS

    parser.add_argument(
        "--segment",
        choices=SEGMENT_METHODS,
        default=None,
        help="find the parts instead of taking the file's: 'components' makes each connected component a part",
    )
    parser.add_argument(
        "--split-components",
        action="store_true",
        help="split each of the file's parts into its connected components (e.g. five legs in one group)",
    )
    parser.add_argument(
        "--min-piece",
        type=float,
        default=MIN_PIECE_FRACTION,
        metavar="FRACTION",
        help=f"with --segment/--split-components: pieces below this share of their part's area merge into "
        f"the nearest piece (default {MIN_PIECE_FRACTION:g})",
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    for name in ("import", "encode"):
        command = subparsers.add_parser(
            name,
            help="encode a segmented mesh (real-set .npz, PartNet folder, GLB/OBJ with parts, PLY) into a shape file",
        )
        command.add_argument("mesh", type=Path, help="segmented mesh file or PartNet folder")
        command.add_argument("--out", type=Path, required=True, help="shape file to write (.shape.npz)")
        fit = command.add_mutually_exclusive_group()
        fit.add_argument(
            "--fit",
            type=float,
            default=DEFAULT_FIT_SECONDS,
            metavar="SECONDS",
            help=f"fit the part codes to the mesh for this long (default {DEFAULT_FIT_SECONDS:g} s; "
            "the encoder alone draws a typical shape)",
        )
        fit.add_argument("--no-fit", dest="fit", action="store_const", const=None, help="keep the encoder's codes")
        add_segment_options(command)
        _add_model_options(command)
        command.set_defaults(func=run_encode)

    for name in ("decode", "export"):
        command = subparsers.add_parser(name, help="decode a shape or session into a mesh (.glb, .obj, .ply)")
        command.add_argument("file", type=Path, help="shape or session file")
        command.add_argument("--out", type=Path, required=True, help="mesh file; the suffix picks the format")
        command.add_argument("--parts", action="store_true", help="also write one mesh per part beside it")
        _add_model_options(command)
        _add_mesh_options(command)
        command.set_defaults(func=run_decode)

    render = subparsers.add_parser("render", help="render a shape or session (or a before/after pair) to PNG")
    render.add_argument("file", type=Path, help="shape or session file")
    render.add_argument("--before", type=Path, default=None, help="render this shape on the left as 'before'")
    render.add_argument("--out", type=Path, required=True, help="PNG file")
    render.add_argument("--size", type=int, default=512, help="picture height and width per view (pixels)")
    render.add_argument(
        "--attention",
        default=None,
        metavar="PART",
        help="colour the mesh by the decoder's attention to this part (an index or a label; a label of "
        "several parts shows their summed weight): heat map from 0 dark purple to 1 yellow (viridis), "
        "with a colour bar",
    )
    _add_model_options(render)
    _add_mesh_options(render)
    render.set_defaults(func=run_render)


def _backend(args: argparse.Namespace):
    from splice_neural.decoding import make_backend

    return make_backend(args.backend, checkpoint=args.checkpoint, device=args.device, precision=args.precision)


def run_encode(args: argparse.Namespace) -> int:
    from splice_core.errors import ShapeFileError
    from splice_core.file_format import save_shape
    from splice_neural.data import ShapeDataError
    from splice_neural.data.import_mesh import load_import_mesh
    from splice_neural.decoding import load_model
    from splice_neural.encoding import encode_imported
    from splice_neural.fitting import FitConfig

    fit = None if args.fit is None else FitConfig(seconds=args.fit)
    try:
        mesh = load_import_mesh(
            args.mesh, segment=args.segment, split=args.split_components, min_piece_fraction=args.min_piece
        )
    except ShapeDataError as error:
        raise ShapeFileError(str(error)) from error
    if mesh.n_parts == 1 and args.segment is None and not args.split_components:
        print(
            f"note: {args.mesh} has only one part ({mesh.part_labels[0]!r}); "
            "to import its connected components as parts, pass --segment components",
            file=sys.stderr,
            flush=True,
        )
    model = load_model(args.checkpoint, device=args.device)
    if fit is not None:
        print(
            f"fitting the part codes to the mesh for up to {fit.seconds:g} s, then judging the fit by its mesh "
            "(--no-fit to skip)",
            flush=True,
        )
    try:
        shape = encode_imported(model, mesh, args.mesh, fit=fit, progress=True)
    except ShapeDataError as error:
        raise ShapeFileError(str(error)) from error
    save_shape(shape, args.out)
    labels = ", ".join(sorted({str(label) for label in shape.labels}))
    fitted = ""
    if fit is not None:
        meta = shape.metadata
        # fit_seconds counts the judge's meshes too; the budget bounds only the steps.
        judging = float(meta.get("fit_judge_seconds", 0.0))
        judged = f", judged its mesh in {judging:.1f} s" if judging > 0 else ""
        fitted = (
            f"; fitted {meta['fit_steps']} steps in {float(meta['fit_seconds']) - judging:.1f} s{judged} "
            f"(loss {float(meta['fit_initial_loss']):.4f} -> {float(meta['fit_final_loss']):.4f}, "
            f"stopped: {meta['fit_stopped']}); {fit_verdict(meta)}"
        )
    print(f"encoded {len(shape)} parts ({labels}){fitted} -> {args.out}")
    return 0


def run_decode(args: argparse.Namespace) -> int:
    from splice_neural.decoding import decode_mesh
    from splice_neural.meshing import export_mesh

    shape = Editor.open(args.file).shape
    start = time.perf_counter()
    result = decode_mesh(
        shape,
        _backend(args),
        resolution=args.resolution,
        method=args.method,
        split_parts=args.parts,
        progress=True,
        follow_shape=True,
    )
    export_mesh(result.mesh, args.out)
    written = [str(args.out)]
    if args.parts and result.parts:
        for index, part_mesh in result.parts.items():
            path = args.out.with_name(f"{args.out.stem}.part{index}{args.out.suffix}")
            export_mesh(part_mesh, path)
            written.append(str(path))
    print(
        json.dumps(
            {
                "faces": len(result.mesh.faces),
                "queries": result.queries,
                "seconds": round(time.perf_counter() - start, 3),
                "written": written,
            }
        )
    )
    return 0


def run_render(args: argparse.Namespace) -> int:
    from splice_neural.render import render_mesh, render_pair, save_png
    from splice_neural.render.colour_bar import with_colour_bar

    backend = _backend(args)
    after, title = _render_mesh(Editor.open(args.file).shape, backend, args)
    size = (args.size, args.size)
    if args.before is None:
        image = render_mesh(after, size=size)
    else:
        before, _ = _render_mesh(Editor.open(args.before).shape, backend, args)
        image = render_pair(before, after, size=size)
    if title is not None:
        image = with_colour_bar(image, title)
    save_png(image, args.out)
    print(f"wrote {args.out}")
    return 0


def _render_mesh(shape, backend, args: argparse.Namespace):
    """The decoded mesh to draw, part-coloured or (with ``--attention``) as a heat map,
    and the colour bar's title (None without one)."""
    from splice_core.selection import normalize_selector, select_parts
    from splice_neural.decoding import decode_mesh
    from splice_neural.meshing.attention import attention_mesh, parts_attention, vertex_attention

    mesh = decode_mesh(shape, backend, resolution=args.resolution, method=args.method, progress=True).mesh
    if args.attention is None:
        return mesh, None
    parts = select_parts(shape, normalize_selector(args.attention))
    weights = vertex_attention(backend.field(shape, with_attention=True), mesh.vertices)
    labels = sorted({shape[i].label or "part" for i in parts})
    title = f"attention: {', '.join(labels)}" + (f" ({len(parts)} parts)" if len(parts) > 1 else f" #{parts[0]}")
    return attention_mesh(mesh, parts_attention(weights, parts)), title
