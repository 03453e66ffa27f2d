"""``splice demo``: the main job on bundled defaults.

Opens the bundled sample chair, applies a sequence of edits (lengthen the legs, tilt
the back, copy the seat as a shelf, delete a leg and undo that), and writes the session
and the final shape to the output folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from splice_core.editor import Editor
from splice_core.samples import sample_shape

#: (op, parameters) applied in order by the demo.
DEMO_EDITS: tuple[tuple[str, dict], ...] = (
    ("scale", {"parts": "leg", "factors": [1.0, 1.3, 1.0]}),
    ("move", {"parts": "leg", "offset": [0.0, -0.03, 0.0]}),
    ("rotate", {"parts": "back", "axis": [1.0, 0.0, 0.0], "degrees": -12.0, "pivot": [0.0, 0.03, -0.22]}),
    ("copy", {"parts": "seat", "offset": [0.0, -0.25, 0.0]}),
    ("scale", {"parts": -1, "factors": [0.9, 0.5, 0.9]}),
    ("delete", {"parts": 2}),
)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="edit the bundled sample chair and write the results")
    parser.add_argument("--out", type=Path, default=Path("splice-demo"), help="output folder (default: splice-demo)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    editor = Editor(sample_shape("chair"))
    editor.save_shape(out / "before.shape.npz")
    for op, params in DEMO_EDITS:
        editor.apply(op, **params)
        print(f"  {op:<7} {params}")
    editor.undo()  # bring the deleted leg back
    print("  undo    (the delete)")
    session = editor.save(out / "demo.session.npz")
    after = editor.save_shape(out / "after.shape.npz")
    print(f"session ({editor.history.cursor} edits, 1 undone): {session}")
    print(f"edited shape: {after}")
    return 0
