"""What bf16 costs each known checkpoint: the measured sign-flip share behind ``--precision auto``.

``benchmarks/precision.py`` decodes the bundled samples densely at 64³ in fp32 and in
bf16 and counts the grid samples whose occupancy sign differs. The result is recorded
here under the sha256 of the checkpoint's ``weights.safetensors``, so a retrained or
replaced checkpoint is unmeasured (and ``auto`` keeps it in fp32) until someone runs
the benchmark on it and adds its line.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from splice_neural.checkpoint_files import WEIGHTS_FILE

#: weights.safetensors sha256 -> share of 64³ grid samples (bundled samples) whose sign
#: differs between bf16 and fp32 (eager backend, CPU autocast on AMX, one thread).
MEASURED_SIGN_FLIP_RATES: dict[str, float] = {
    # splice_neural/assets/checkpoints/default since December 20 (the v2 run, step 11,999;
    # measured on an AMD EPYC with AVX-512-BF16, two threads): 7 of 274,625 samples
    # (0.44 % of the 1,595 with |logit| < 1); largest logit change 0.16.
    "18461d45b5d8ea405bd309aa03d901e7000bc500726de2466e663f9a604c2fea": 7 / 274625,
    # the v2 run at step 8111, shipped before it:
    # 6 of 274,625 samples (0.43 % of the 1,401 with |logit| < 1); largest logit change 0.16.
    "4099c0ace7cbe882856dcb83f2a573f787a84fdf0aa1c2cf053a1c6f733c10c9": 6 / 274625,
    # the checkpoint shipped before it: 88 of 274,625 samples (1.1 % of the
    # 8,169 samples with |logit| < 1); largest logit change 0.19.
    "ddb3ae0b3f5939ccb4f6f42537177edd5879c43b69ec30231cfee2519b0f8f9c": 88 / 274625,
    # training/v2/checkpoint (step 4802), the sample re-encoded by it: 14 of 274,625
    # (0.5 % of the 2,701 near the surface); largest logit change 0.16.
    "043304559b1d4d4e876cd2cc14b72975f76baf88c87d71e04531299b0e3c0da2": 14 / 274625,
}


def weights_digest(directory: str | os.PathLike[str]) -> str:
    """sha256 (hex) of the checkpoint's weights file."""
    digest = hashlib.sha256()
    with open(Path(directory) / WEIGHTS_FILE, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def measured_sign_flip_rate(directory: str | os.PathLike[str]) -> float | None:
    """The recorded bf16 sign-flip share of the checkpoint in ``directory``, or None if unmeasured."""
    try:
        return MEASURED_SIGN_FLIP_RATES.get(weights_digest(directory))
    except OSError:
        return None
