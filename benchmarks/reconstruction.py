"""Reconstruction and editing fidelity of a checkpoint (JSON); see splice_apps.evaluation.fidelity."""

import sys

from splice_apps.evaluation.fidelity import main

if __name__ == "__main__":
    sys.exit(main())
