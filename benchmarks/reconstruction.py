"""Reconstruction and editing fidelity of a checkpoint (JSON); see splice_core.evaluation.fidelity."""

import sys

from splice_core.evaluation.fidelity import main

if __name__ == "__main__":
    sys.exit(main())
