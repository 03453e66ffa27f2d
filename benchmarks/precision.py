"""bf16 against fp32: how many grid samples change occupancy sign, printed as one JSON object.

For each bundled sample shape (:mod:`splice_core.samples`) the decoder is evaluated
densely on the ``--resolution`` corner grid over the decoding box, once in fp32 and
once under bf16 autocast, with the same backend. A *sign flip* is a sample inside in
one and outside in the other; ``sign_flip_rate`` is flips over all samples, the number
``--precision auto`` compares with ``MAX_BF16_SIGN_FLIP_RATE`` (0.1 %). Also reported:
flips among samples near the surface (|fp32 logit| < 1), the largest logit change,
whether this CPU has bf16 units, and the checkpoint weights' sha256 (the key under
which :mod:`splice_neural.precision` records the rate).

It measures agreement, not speed, so it can run on a busy machine. With a checkpoint
other than the bundled one, each sample is re-encoded by that checkpoint first (the
bundled codes belong to the bundled network).

    python benchmarks/precision.py [--checkpoint DIR] [--resolution 64] [--backend eager]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from splice_backends.hardware import cpu_has_bf16_units
from splice_core.backend import DECODING_BOX
from splice_core.precision import MAX_BF16_SIGN_FLIP_RATE
from splice_core.samples import BUNDLED, sample_shape
from splice_neural.decoding import default_checkpoint_dir, load_model, make_backend
from splice_neural.meshing.corner_grid import dense_logits
from splice_neural.precision import weights_digest

#: |fp32 logit| below this counts as "near the surface".
NEAR_SURFACE = 1.0


def compare(fp32_logits: np.ndarray, bf16_logits: np.ndarray) -> dict:
    """Sign flips and logit changes between two (N,) logit arrays of the same samples."""
    flips = (fp32_logits > 0) != (bf16_logits > 0)
    near = np.abs(fp32_logits) < NEAR_SURFACE
    return {
        "samples": int(flips.size),
        "sign_flips": int(flips.sum()),
        "sign_flip_rate": float(flips.mean()),
        "inside_fp32": int((fp32_logits > 0).sum()),
        "near_surface_samples": int(near.sum()),
        "near_surface_flip_rate": float(flips[near].mean()) if near.any() else 0.0,
        "max_abs_logit_change": float(np.abs(fp32_logits - bf16_logits).max()),
        "mean_abs_logit_change": float(np.abs(fp32_logits - bf16_logits).mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=None, help="checkpoint folder (default: bundled)")
    parser.add_argument("--resolution", type=int, default=64, help="grid cells per axis (samples: +1 per axis)")
    parser.add_argument("--backend", default="eager", help="a backend with bf16: eager or torchscript")
    args = parser.parse_args()

    directory = args.checkpoint or default_checkpoint_dir()
    model = load_model(directory)
    bundled = Path(directory).resolve() == default_checkpoint_dir().resolve()
    backends = {p: make_backend(args.backend, model=model, device="cpu", precision=p) for p in ("fp32", "bf16")}
    report: dict = {
        "checkpoint": str(directory),
        "weights_sha256": weights_digest(directory),
        "backend": args.backend,
        "resolution": args.resolution,
        "box": list(DECODING_BOX),
        "threads": torch.get_num_threads(),
        "cpu_has_bf16_units": cpu_has_bf16_units(),
        "max_rate_for_auto": MAX_BF16_SIGN_FLIP_RATE,
        "shapes": {},
    }
    flips = samples = 0
    for name in BUNDLED:
        if bundled:
            shape = sample_shape(name)
        else:
            from splice_neural.samples import encode_sample

            shape = encode_sample(model, name)
        logits = {
            p: dense_logits(backend.field(shape, with_attention=False), args.resolution).volume.reshape(-1)
            for p, backend in backends.items()
        }
        row = compare(logits["fp32"], logits["bf16"])
        report["shapes"][name] = row
        flips += row["sign_flips"]
        samples += row["samples"]
    report["sign_flip_rate"] = flips / samples
    report["bf16_allowed_by_auto"] = report["sign_flip_rate"] <= MAX_BF16_SIGN_FLIP_RATE
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
