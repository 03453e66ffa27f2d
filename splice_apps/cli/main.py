"""Entry point of the ``splice`` command."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from splice_core.errors import SpliceError

#: Modules that each add sub-commands through ``register(subparsers)``.
COMMAND_MODULES: tuple[str, ...] = (
    "splice_apps.cli.cmd_data",
    "splice_apps.cli.cmd_demo",
    "splice_apps.cli.cmd_eval",
    "splice_apps.cli.cmd_generate",
    "splice_apps.cli.cmd_interpolate",
    "splice_apps.cli.cmd_mesh",
    "splice_apps.cli.cmd_ops",
    "splice_apps.cli.cmd_serve",
    "splice_apps.cli.cmd_session",
    "splice_apps.cli.cmd_train",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="splice",
        description="Part-level editing of 3D shapes with a neural implicit representation.",
    )
    parser.add_argument(
        "--traceback", action="store_true", help="show the full traceback on errors (also SPLICE_TRACEBACK=1)"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (SpliceError, OSError, ValueError) as error:  # bad input: one line, no traceback
        if args.traceback or os.environ.get("SPLICE_TRACEBACK"):
            raise
        print(f"splice: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("splice: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
