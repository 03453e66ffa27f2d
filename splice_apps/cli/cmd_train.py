"""``splice train``: train the SPLICE network on a prepared data cache.

The options and the run live in :mod:`splice_neural.train.command` (shared with
``python -m splice_neural.train``, what torchrun launches).
"""

from __future__ import annotations

import argparse

from splice_neural.train.command import add_arguments, run


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``train`` sub-command."""
    parser = subparsers.add_parser("train", help="train the network on a data cache")
    add_arguments(parser)
    parser.set_defaults(func=run)
