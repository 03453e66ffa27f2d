"""``splice eval``: reconstruction and editing fidelity of a checkpoint on held-out shapes,
or, with ``--diffusion``, the diffusion features of a diffusion checkpoint."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    from splice_apps.evaluation.fidelity import add_arguments, run

    parser = subparsers.add_parser(
        "eval",
        help="IoU of reconstructions and of move/rotate/scale edits, and the ghost fraction (JSON); "
        "with --diffusion DIR --out OUTDIR: refine, generation and completion of a diffusion model",
    )
    add_arguments(parser)
    parser.set_defaults(func=run)
