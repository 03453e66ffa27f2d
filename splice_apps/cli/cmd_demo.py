"""``splice demo``: the main job on bundled defaults.

Opens the bundled sample chair, applies a sequence of edits (lengthen the legs, tilt
the back, copy the seat as a shelf, delete a leg and undo that), writes the session and
both shapes, and, with the bundled checkpoint, decodes both into meshes (GLB) and a
before/after picture (PNG).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from splice_apps.cli.arguments import resolution
from splice_core.editor import Editor
from splice_core.samples import sample_shape
from splice_core.shape import PartShape
from splice_ops.copy import CopyOp
from splice_ops.delete import DeleteOp
from splice_ops.rotate import RotateOp
from splice_ops.scale import ScaleOp


def demo_edits(shape: PartShape) -> tuple[tuple[str, dict], ...]:
    """(op, parameters) applied in order by the demo to the bundled chair."""
    seat = next(part for part in shape.parts if part.label == "seat")
    seat_height = float(seat.g.center[1])
    return (
        # legs 30 % longer, growing downwards from the seat (the pivot's x and z do not matter)
        (ScaleOp.name, {"parts": "leg", "factors": [1.0, 1.3, 1.0], "pivot": [0.0, seat_height, 0.0]}),
        (RotateOp.name, {"parts": "back", "axis": [1.0, 0.0, 0.0], "degrees": -12.0, "pivot": "group"}),
        (CopyOp.name, {"parts": "seat", "offset": [0.0, -0.22, 0.0]}),
        (ScaleOp.name, {"parts": -1, "factors": [0.9, 0.6, 0.9]}),
        (DeleteOp.name, {"parts": 2}),
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="edit the bundled sample chair, write meshes and a before/after PNG")
    parser.add_argument("--out", type=Path, default=Path("splice-demo"), help="output folder (default: splice-demo)")
    parser.add_argument("--resolution", type=resolution, default=128, help="meshing grid (64, 128, 256)")
    parser.add_argument("--no-mesh", action="store_true", help="only edit and save the shapes; skip decoding")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    editor = Editor(sample_shape("chair"))
    before = editor.shape
    editor.save_shape(out / "before.shape.npz")
    for op, params in demo_edits(before):
        editor.apply(op, **params)
        print(f"  {op:<7} {json.dumps(params)}")
    editor.undo()  # bring the deleted leg back
    print("  undo    (the delete)")
    written = [editor.save(out / "demo.session.npz"), editor.save_shape(out / "after.shape.npz")]
    from splice_neural.decoding import default_checkpoint_dir

    if args.no_mesh:
        pass
    elif not (default_checkpoint_dir() / "config.json").is_file():
        print(f"no checkpoint in {default_checkpoint_dir()}; skipping meshes (edits and session saved)")
    else:
        written += _decode_pair(before, editor.shape, out, args.resolution)
    print(f"{editor.history.cursor} edits applied (1 undone); wrote:")
    for path in written:
        print(f"  {path}")
    return 0


def _decode_pair(before, after, out: Path, resolution: int) -> list[Path]:
    from splice_neural.decoding import decode_mesh, make_backend
    from splice_neural.meshing import export_mesh
    from splice_neural.render import render_pair_png

    backend = make_backend("eager")
    meshes = {}
    for name, shape in (("before", before), ("after", after)):
        start = time.perf_counter()
        result = decode_mesh(shape, backend, resolution=resolution)
        meshes[name] = result.mesh
        export_mesh(result.mesh, out / f"{name}.glb")
        print(
            f"  decoded {name}: {len(result.mesh.faces)} faces, {result.queries} queries, "
            f"{time.perf_counter() - start:.1f} s"
        )
    picture = render_pair_png(meshes["before"], meshes["after"], out / "before_after.png", size=(512, 512))
    return [out / "before.glb", out / "after.glb", picture]
