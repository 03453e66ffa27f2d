"""Decoder points per second against the points per decoder call, printed as one JSON object.

For the bundled sample chair (6 parts) and a real test chair (``partnet_2320``, 19 parts
when the data folder is there): a dense 48³ grid of queries, decoded through each
backend's field at every batch size, eager and TorchScript at fp32 and bf16 and ONNX
Runtime at fp32, all in one run. The backends' CPU default
(:data:`splice_backends.torch_backend.CPU_BATCH`) comes from this.

    python benchmarks/batch_size.py [--data ../shared/data] [--sizes 4096 8192 16384 32768 65536]

Timings are only meaningful on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

VARIANTS = (("eager", "fp32"), ("eager", "bf16"), ("torchscript", "fp32"), ("torchscript", "bf16"), ("onnx", "fp32"))


def rate(backend, shape, points: np.ndarray) -> float:
    """Points per second of one pass over ``points`` (after one warm-up call)."""
    field = backend.field(shape, with_attention=True)
    field(points[: backend.batch_size])
    start = time.perf_counter()
    field(points)
    return len(points) / (time.perf_counter() - start)


def main() -> None:
    from splice_core.errors import InvalidValueError, MissingDependencyError
    from splice_neural.decoding import load_model, make_backend
    from splice_neural.encoding import encode_file
    from splice_neural.meshing.corner_grid import GridSpec
    from splice_neural.samples import encode_sample

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--sizes", type=int, nargs="+", default=[4096, 8192, 16384, 32768, 65536])
    parser.add_argument("--resolution", type=int, default=48)
    args = parser.parse_args()

    model = load_model(args.checkpoint)
    shapes = [("sample-chair", encode_sample(model))]
    real = Path(args.data) / "chair" / "test" / "partnet_2320.npz"
    if real.is_file():
        shapes.append((real.name, encode_file(model, real)))
    spec = GridSpec(bounds=(-0.55, 0.55), resolution=args.resolution)
    points = spec.points(np.arange(spec.size)).astype(np.float32)
    report: dict = {"threads": torch.get_num_threads(), "points": len(points), "rows": []}
    for name, precision in VARIANTS:
        for size in args.sizes:
            try:
                backend = make_backend(name, model=model, device="cpu", precision=precision, batch_size=size)
            except (InvalidValueError, MissingDependencyError) as error:
                report.setdefault("not_run", {})[f"{name}_{precision}"] = str(error)
                break
            for shape_name, shape in shapes:
                report["rows"].append(
                    {
                        "backend": name,
                        "precision": precision,
                        "batch_size": size,
                        "shape": shape_name,
                        "parts": shape.n_valid,
                        "points_per_second": round(rate(backend, shape, points)),
                    }
                )
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
