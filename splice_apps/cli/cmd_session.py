"""Session commands: ``new``, ``edit``, ``refine``, ``undo``, ``redo``, ``history``, ``show``, ``replay``.

A session file holds a shape and its whole edit history; every command that changes
it rewrites it atomically, and a failing command leaves it untouched.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterable
from pathlib import Path

from splice_core.diffusion_service import DIFFUSION_SERVICE
from splice_core.editor import Editor
from splice_core.errors import InvalidValueError
from splice_core.file_format import load_shape
from splice_core.params import parse_params
from splice_core.samples import BUNDLED, sample_shape


def register(subparsers: argparse._SubParsersAction) -> None:
    new = subparsers.add_parser("new", help="start a session file from a shape file or a bundled sample")
    new.add_argument("session", type=Path, help="session file to create (e.g. chair.session.npz)")
    source = new.add_mutually_exclusive_group()
    source.add_argument("--shape", type=Path, help="a shape file (.shape.npz) to start from")
    source.add_argument("--sample", choices=BUNDLED, default=None, help="a bundled sample (default: chair)")
    new.add_argument("--force", action="store_true", help="overwrite an existing session file")
    new.set_defaults(func=run_new)

    edit = subparsers.add_parser(
        "edit",
        help="apply one edit operation to a session",
        description="Apply OP with parameters given as -p NAME=VALUE, e.g. "
        "`splice edit s.npz move -p parts=leg -p offset=0,0.05,0`. See `splice ops`.",
    )
    edit.add_argument("session", type=Path)
    edit.add_argument("op", help="operation name (see `splice ops`)")
    edit.add_argument("-p", "--param", action="append", default=[], metavar="NAME=VALUE", help="op parameter")
    edit.add_argument("--seed", type=int, default=None, help="seed for ops that use randomness")
    edit.add_argument(
        "--diffusion", type=Path, default=None, help="diffusion checkpoint folder for `refine` (default: bundled)"
    )
    edit.add_argument(
        "--reference", action="append", default=[], metavar="NAME=FILE", help="a shape file ops can read (mix source)"
    )
    edit.set_defaults(func=run_edit)

    refine = subparsers.add_parser(
        "refine",
        help="refine a session's shape with the diffusion model (one undoable edit)",
        description="Noise the current shape's part tokens to step T and denoise them; the same as "
        "`splice edit SESSION refine -p t=T ...`.",
    )
    refine.add_argument("session", type=Path)
    refine.add_argument("-t", type=int, default=100, help="noise level 0..1000 (default 100, the paper's)")
    refine.add_argument("--steps", type=int, default=None, help="denoising steps (default: t, every step)")
    held = refine.add_mutually_exclusive_group()
    held.add_argument(
        "--keep-positions",
        action="store_true",
        help="re-draw every part, holding its centre (keep=positions; the default holds whole the parts the "
        "model finds plausible and refines the rest so)",
    )
    held.add_argument("--keep-poses", action="store_true", help="hold every part's pose and refine only the part codes")
    held.add_argument(
        "--free",
        action="store_true",
        help="let the model move the part centres too (keep=none; the bundled model scatters parts when it does)",
    )
    refine.add_argument("--keep-parts", default=None, metavar="PARTS", help="parts to hold unchanged, e.g. seat,0")
    refine.add_argument("--seed", type=int, default=None, help="seed (default: derived from the session)")
    refine.add_argument("--diffusion", type=Path, default=None, help="diffusion checkpoint folder (default: bundled)")
    refine.set_defaults(func=run_refine)

    for name, helptext in (("undo", "undo the last edit"), ("redo", "redo the last undone edit")):
        command = subparsers.add_parser(name, help=helptext)
        command.add_argument("session", type=Path)
        command.add_argument("-n", "--steps", type=int, default=1, help="how many steps")
        command.set_defaults(func=run_undo_redo, action=name)

    history = subparsers.add_parser("history", help="list a session's edits")
    history.add_argument("session", type=Path)
    history.add_argument("--json", action="store_true")
    history.set_defaults(func=run_history)

    show = subparsers.add_parser("show", help="list the parts of a session's current shape or of a shape file")
    show.add_argument("file", type=Path)
    show.add_argument("--json", action="store_true")
    show.set_defaults(func=run_show)

    replay = subparsers.add_parser("replay", help="re-run a session's edits from its original shape and check them")
    replay.add_argument("session", type=Path)
    replay.add_argument(
        "--diffusion",
        type=Path,
        default=None,
        metavar="DIR",
        help="diffusion checkpoint for refine/vary steps (default: the bundled one)",
    )
    replay.set_defaults(func=run_replay)


def run_new(args: argparse.Namespace) -> int:
    if args.session.exists() and not args.force:
        raise InvalidValueError(f"{args.session} exists; pass --force to overwrite it")
    shape = load_shape(args.shape) if args.shape else sample_shape(args.sample or "chair")
    Editor(shape).save(args.session)
    print(f"created {args.session} with {len(shape)} parts")
    return 0


def _services(op_classes: Iterable[type], args: argparse.Namespace) -> dict:
    """Load the services the given ops declare they need (only those, once each)."""
    services = {}
    needing = sorted({c.name for c in op_classes if DIFFUSION_SERVICE in c.services})
    if needing:
        from splice_neural.checkpoint_files import CONFIG_FILE
        from splice_neural.diffusion.checkpoint import DEFAULT_DIFFUSION_DIR, load_diffusion

        directory = args.diffusion or DEFAULT_DIFFUSION_DIR
        if not (Path(directory) / CONFIG_FILE).is_file():
            raise InvalidValueError(
                f"{', '.join(needing)} needs a diffusion checkpoint; none in {directory} (see `splice diffusion-train`)"
            )
        services[DIFFUSION_SERVICE] = load_diffusion(directory)
    return services


def run_edit(args: argparse.Namespace) -> int:
    editor = Editor.open(args.session)
    editor.services.update(_services([editor.registry.op_class(args.op)], args))
    for pair in args.reference:
        name, sep, file = pair.partition("=")
        if not sep:
            raise InvalidValueError(f"--reference {pair!r}: expected NAME=FILE")
        editor.add_reference(name, Editor.open(file).shape)
    editor.apply(args.op, seed=args.seed, **parse_params(args.param))
    editor.save(args.session)
    entry = editor.history.entries[editor.history.cursor - 1]
    print(f"{args.session}: step {editor.history.cursor}: {entry.op} {json.dumps(dict(entry.params))}")
    return 0


def run_refine(args: argparse.Namespace) -> int:
    params = [f"t={args.t}"]
    if args.steps is not None:
        params.append(f"steps={args.steps}")
    keep = "poses" if args.keep_poses else "none" if args.free else "positions" if args.keep_positions else "plausible"
    params.append(f"keep={keep}")
    if args.keep_parts:
        params.append(f"keep_parts={args.keep_parts}")
    edit_args = argparse.Namespace(
        session=args.session, op="refine", param=params, seed=args.seed, diffusion=args.diffusion, reference=[]
    )
    return run_edit(edit_args)


def run_undo_redo(args: argparse.Namespace) -> int:
    if args.steps < 1:
        raise InvalidValueError(f"-n/--steps: expected a whole number >= 1, got {args.steps}")
    editor = Editor.open(args.session)
    step = editor.undo if args.action == "undo" else editor.redo
    for _ in range(args.steps):
        step()
    editor.save(args.session)
    print(f"{args.session}: at step {editor.history.cursor} of {len(editor.history.entries)}")
    return 0


def run_history(args: argparse.Namespace) -> int:
    history = Editor.open(args.session).history
    rows = [
        {"step": k + 1, "op": e.op, "params": dict(e.params), "seed": e.seed, "applied": k < history.cursor}
        for k, e in enumerate(history.entries)
    ]
    if args.json:
        print(json.dumps({"cursor": history.cursor, "entries": rows}, indent=2))
        return 0
    print(f"step 0: original ({len(history.original)} parts)" + ("  <- current" if history.cursor == 0 else ""))
    for row in rows:
        marker = "  <- current" if row["step"] == history.cursor else ("" if row["applied"] else "  (undone)")
        print(f"step {row['step']}: {row['op']} {json.dumps(row['params'])}{marker}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    shape = Editor.open(args.file).shape
    rows = [
        {
            "index": i,
            "label": p.label,
            "name": p.name,
            "valid": p.valid,
            "center": [round(v, 4) for v in p.g.center.tolist()],
            "radii": [round(v, 4) for v in p.g.radii.tolist()],
        }
        for i, p in enumerate(shape.parts)
    ]
    if args.json:
        print(json.dumps({"metadata": dict(shape.metadata), "parts": rows}, indent=2))
        return 0
    print(f"{len(shape)} parts ({shape.n_valid} valid), latent size {shape.dim_z}")
    for row in rows:
        state = "" if row["valid"] else "  (deleted)"
        named = f"  (named {row['name']!r})" if row["name"] not in (None, row["label"]) else ""
        print(
            f"  [{row['index']:>2}] {str(row['label']):<12} center {row['center']} radii {row['radii']}{state}{named}"
        )
    return 0


def run_replay(args: argparse.Namespace) -> int:
    editor = Editor.open(args.session)
    recorded = {entry.op for entry in editor.history.entries}
    editor.services.update(_services([editor.registry.op_class(name) for name in recorded], args))
    editor.replay()
    print(f"{args.session}: replay of {editor.history.cursor} edits reproduces the recorded shape exactly")
    return 0
