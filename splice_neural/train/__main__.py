"""``python -m splice_neural.train`` — the ``splice train`` command, for torchrun.

Example: ``python -m torch.distributed.run --standalone --nproc_per_node 2
-m splice_neural.train --data cache/ --out runs/ddp --minutes 90``.
"""

from __future__ import annotations

import argparse
import sys

from splice_neural.train.command import add_arguments, run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m splice_neural.train", description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
