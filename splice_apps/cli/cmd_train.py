"""``splice train`` and ``splice distill``: train the SPLICE network, or a smaller decoder for it.

The options and the runs live in :mod:`splice_neural.train.command` (shared with
``python -m splice_neural.train``, what torchrun launches) and
:mod:`splice_neural.train.distill_command`.
"""

from __future__ import annotations

import argparse

from splice_neural.train import command, distill_command


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``train`` and ``distill`` sub-commands."""
    parser = subparsers.add_parser("train", help="train the network on a data cache")
    command.add_arguments(parser)
    parser.set_defaults(func=command.run)
    distill = subparsers.add_parser(
        "distill", help="train a smaller, faster decoder that imitates a checkpoint's (same codes, same encoder)"
    )
    distill_command.add_arguments(distill)
    distill.set_defaults(func=distill_command.run)
