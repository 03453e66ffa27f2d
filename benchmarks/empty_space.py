"""How empty the decoded field is beyond k σ of every part: the measurement behind
``splice_neural/meshing/empty_space.py``, printed as one JSON object.

For the sample chair (encoded by the checkpoint) and real test chairs, a dense grid
over the decoding box; for each k, the share of the grid beyond ``k σ + margin`` of
every part (what would be skipped), how many of those samples the network decodes as
inside, and the largest logit there.

    python benchmarks/empty_space.py [--checkpoint DIR] [--resolution 128] [--chairs partnet_2320 ...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from splice_neural.decoding import load_model, make_backend
from splice_neural.meshing.corner_grid import dense_logits
from splice_neural.meshing.empty_space import EMPTY_MARGIN, empty_space

SIGMAS = (3.0, 3.5, 4.0, 5.0, 6.0)


def rows(backend, shape, name: str, resolution: int, margin: float) -> dict:
    grid = dense_logits(backend.field(shape, with_attention=False), resolution)
    out = {"shape": name, "resolution": resolution, "margin": margin, "beyond": {}}
    for k in SIGMAS:
        beyond = empty_space(grid.spec, shape, sigmas=k, margin=margin)
        logits = grid.volume[beyond]
        out["beyond"][str(k)] = {
            "grid_share": round(float(beyond.mean()), 4),
            "inside_samples": int((logits > 0).sum()),
            "max_logit": round(float(logits.max()), 2) if logits.size else None,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--margin", type=float, default=EMPTY_MARGIN)
    parser.add_argument("--chairs", nargs="*", default=["partnet_2320", "partnet_3223", "partnet_470"])
    args = parser.parse_args()
    from splice_neural.encoding import encode_file
    from splice_neural.samples import encode_sample

    model = load_model(args.checkpoint)
    backend = make_backend("eager", model=model, device="cpu")
    shapes = [("sample-chair", encode_sample(model))]
    for stem in args.chairs:
        path = Path(args.data) / "chair" / "test" / f"{stem}.npz"
        if path.is_file():
            shapes.append((path.name, encode_file(model, path)))
    report = {
        "checkpoint": args.checkpoint or "default",
        "rows": [rows(backend, shape, name, args.resolution, args.margin) for name, shape in shapes],
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
