"""``splice serve``: the interactive browser editor.

Opens a session file, a shape file or a bundled sample, decodes it and serves the
editor page on http://127.0.0.1:8080/?token=... (loopback only unless ``--host`` says
otherwise; the API needs the per-run token in that URL). Save, export and mix sources
from the page are confined to the workspace: ``--workspace DIR``, or else the folder
the session file is saved in.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from splice_apps.cli.arguments import add_precision_option, resolution
from splice_core.editor import Editor
from splice_core.errors import InvalidValueError
from splice_core.file_format import peek_format
from splice_core.samples import BUNDLED, sample_shape
from splice_core.session_file import SESSION_FORMAT

if TYPE_CHECKING:
    from splice_apps.server.workspace import Workspace

DEFAULT_TARGET = "chair"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "serve",
        help="edit a shape in the browser (select, move, rotate, scale, copy, delete, mix, undo)",
        description="Serve the browser editor for a session file, a shape file or a bundled sample.",
    )
    parser.add_argument(
        "target",
        nargs="?",
        default=DEFAULT_TARGET,
        metavar="SESSION_OR_SHAPE",
        help=f"a session or shape file, or a bundled sample ({', '.join(BUNDLED)}; default: {DEFAULT_TARGET})",
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default: 127.0.0.1, this machine only)")
    parser.add_argument("--port", type=int, default=8080, help="port (default: 8080; 0 picks a free one)")
    parser.add_argument("--resolution", type=resolution, default=64, help="meshing grid resolution (default: 64)")
    parser.add_argument(
        "--method", choices=("coarse_to_fine", "dense"), default="coarse_to_fine", help="meshing method"
    )
    parser.add_argument(
        "--backend",
        default="eager",
        help="decoder backend: eager (default), torchscript, onnx, a plugin's, or 'proxy' (part boxes, no network)",
    )
    add_precision_option(parser)
    parser.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help="model checkpoint folder, or a bundled one by name: default, fast (default: default)",
    )
    parser.add_argument(
        "--preview",
        default=None,
        metavar="CHECKPOINT",
        help="a faster decoder of the same codes whose mesh shows at once after each edit, until the main "
        "one's is ready: a folder or a bundled name, or 'none' (default: fast with the default checkpoint)",
    )
    parser.add_argument("--device", default=None, help="cpu, cuda, ... (default: automatic)")
    parser.add_argument(
        "--reference",
        action="append",
        default=[],
        metavar="[NAME=]FILE",
        help="a shape to mix parts from: a shape/session file or sample:NAME (repeatable)",
    )
    parser.add_argument("--session", type=Path, default=None, help="where Save writes the session")
    parser.add_argument(
        "--workspace",
        type=Path,
        default=None,
        metavar="DIR",
        help="the only folder the page may save, export and load mix sources in "
        "(default: the session file's folder); it must exist",
    )
    parser.add_argument(
        "--diffusion",
        type=Path,
        default=None,
        help="diffusion checkpoint for the refine op (default: the bundled one, when present)",
    )
    parser.add_argument("--no-diffusion", action="store_true", help="do not load a diffusion model (faster start)")
    parser.set_defaults(func=run)


def load_diffusion_service(directory: Path | None) -> tuple[object | None, str]:
    """The diffusion model for ``refine`` and a line saying what was loaded.

    An explicit ``directory`` must hold a checkpoint; the bundled default is optional
    (without it the editor works, and ``refine`` says what is missing).
    """
    from splice_neural.diffusion.checkpoint import DEFAULT_DIFFUSION_DIR, load_diffusion

    folder = directory or DEFAULT_DIFFUSION_DIR
    if not (Path(folder) / "config.json").is_file():
        if directory is not None:
            raise InvalidValueError(f"--diffusion {directory}: no diffusion checkpoint there (no config.json)")
        return None, "refine unavailable: no bundled diffusion checkpoint"
    return load_diffusion(folder), f"refine uses the diffusion model in {folder}"


def _stop_on_interrupt() -> None:
    """Make Ctrl-C (SIGINT) and SIGTERM stop the server even when this process inherited
    SIGINT as ignored (Python then installs no handler of its own: launchers, ``nohup``,
    some test runners)."""
    if threading.current_thread() is not threading.main_thread():
        return

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, interrupt)


def open_target(target: str) -> tuple[Editor, Path]:
    """The editor for ``target`` and where its session is saved by default."""
    path = Path(target)
    if path.exists():
        editor = Editor.open(path)
        if peek_format(path) == SESSION_FORMAT:
            return editor, path
        stem = path.name.removesuffix(".npz").removesuffix(".shape")
        return editor, path.with_name(f"{stem}.session.npz")
    if target in BUNDLED:
        return Editor(sample_shape(target)), Path(f"{target}.session.npz")
    raise InvalidValueError(f"{target!r}: no such file, and not a bundled sample ({', '.join(BUNDLED)})")


def choose_workspace(workspace: Path | None, session_path: Path, explicit_session: bool) -> tuple[Workspace, Path]:
    """The workspace and the session path inside it.

    Without ``--workspace`` the workspace is the session file's folder. With it, a
    default session path outside moves into the workspace (same name); an explicit
    ``--session`` outside it is an error.
    """
    from splice_apps.server.workspace import Workspace

    if workspace is None:
        return Workspace(session_path.resolve().parent), session_path
    chosen = Workspace(workspace)
    if not chosen.contains(session_path.resolve()):
        if explicit_session:
            raise InvalidValueError(f"--session {session_path} is outside --workspace {workspace}")
        session_path = chosen.root / session_path.name
    return chosen, session_path


def network_for_import(model: object | None, checkpoint: Path | None, device: str | None):
    """What the editor's import encodes with: the decoding network, or (``--backend
    proxy``, which has none) the checkpoint's, loaded at the first import."""
    if model is not None:
        return lambda: model
    from splice_neural.decoding import load_model

    return lambda: load_model(checkpoint, device=device)


def run(args: argparse.Namespace) -> int:
    from splice_apps.server import EditorApp, EditorServer, EditorState, build_backend
    from splice_apps.server.backends import build_preview
    from splice_apps.server.mesh_import import MeshImporter
    from splice_apps.server.server import is_loopback

    editor, session_path = open_target(args.target)
    workspace, session_path = choose_workspace(args.workspace, args.session or session_path, args.session is not None)
    shape = editor.shape
    diffusion, diffusion_line = (
        (None, "refine off (--no-diffusion)") if args.no_diffusion else load_diffusion_service(args.diffusion)
    )
    if diffusion is not None:
        editor.services["diffusion"] = diffusion
    print(diffusion_line, flush=True)
    editor.add_reference("original", editor.history.original)
    editor.add_reference("sample-chair", sample_shape("chair"))

    choice = build_backend(
        args.backend,
        latent_dim=shape.dim_z or 128,
        checkpoint=args.checkpoint,
        device=args.device,
        precision=args.precision,
    )
    if choice.warning:
        bar = "!" * 78
        print(f"{bar}\nsplice serve: WARNING: {choice.warning}\n{bar}", file=sys.stderr, flush=True)
    preview, preview_line = build_preview(
        choice, args.backend, args.preview, args.checkpoint, device=args.device, precision=args.precision
    )
    print(preview_line, flush=True)
    state = EditorState(
        editor,
        choice.backend,
        resolution=args.resolution,
        method=args.method,
        session_path=session_path,
        export_path=session_path.with_name(session_path.name.removesuffix(".npz").removesuffix(".session") + ".glb"),
        backend_label=choice.label,
        preview_backend=None if preview is None else preview.backend,
        preview_label=None if preview is None else preview.label,
    )
    for spec in args.reference:
        name, sep, file = spec.partition("=")
        if sep:
            state.add_source(file, name)
        else:
            state.add_source(spec)

    start = time.perf_counter()
    decoded = state.mesh()
    print(
        f"decoded {args.target}: {len(shape)} parts, {decoded.n_faces} faces at {args.resolution}^3 "
        f"in {time.perf_counter() - start:.2f} s ({choice.label})",
        flush=True,
    )
    importer = MeshImporter(network_for_import(choice.model, args.checkpoint, args.device))
    server = EditorServer(EditorApp(state, workspace=workspace, importer=importer), host=args.host, port=args.port)
    if not is_loopback(args.host):
        print(
            f"splice serve: WARNING: listening on {args.host}: anyone who can reach it and has the URL's "
            "token can read and write files in the workspace as this user (save, export, mix sources), "
            "over plain HTTP",
            file=sys.stderr,
            flush=True,
        )
    print(f"workspace (save, export, mix sources, imported sessions): {workspace.root}", flush=True)
    print(f"SPLICE editor on {server.url}  (Ctrl-C stops it)", flush=True)
    _stop_on_interrupt()
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        print("\nstopped", flush=True)
    return 0
