"""Edit-to-mesh of two checkpoints, loaded in one process and timed alternately (one JSON object).

``benchmarks/meshing.py`` measures one checkpoint per run, and on a shared machine whose
speed drifts between runs two runs are hard to compare. This script loads both
checkpoints, encodes the shapes with the default one (both decoders read the same
codes), and for each edit (a move of the smallest and the largest part, and the largest
seat and leg by label, of the sample chair and of ``partnet_3223``) alternates the two
``--repeats`` times: the incremental update after the edit and a full decode of the edited
shape, each timed, at 64³ on the chosen backend. Reported per edit and checkpoint: the
medians and the (deterministic) query counts.

    python benchmarks/edit_checkpoints.py training/fast/checkpoint fast [--repeats 7] [--backend torchscript]

Timings are only meaningful on a quiet machine; compare the two columns of one run.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch
from meshing import edit_picks, edit_targets

from splice_core.editor import Editor
from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.samples import encode_sample

#: The move every edit makes (world units), as in ``benchmarks/meshing.py``.
MOVE = (0.06, 0.0, 0.04)
#: Real test chairs edited besides the sample chair, when the data folder has them.
EDIT_SHAPES = ("partnet_3223",)


def timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def compare_edit(backends: dict, shape, index: int, repeats: int, resolution: int) -> dict:
    """Update and full decode after moving part ``index``, alternating the backends."""
    editor = Editor(shape)
    editor.apply("move", parts=index, offset=MOVE)
    after = editor.shape
    before = {name: decode_mesh(shape, b, resolution=resolution) for name, b in backends.items()}
    seconds = {name: {"update": [], "full": []} for name in backends}
    queries = {}
    for _ in range(repeats):
        for name, backend in backends.items():
            t_update, update = timed(
                lambda b=backend, n=name: decode_mesh(
                    after, b, resolution=resolution, previous=before[n], previous_shape=shape
                )
            )
            t_full, full = timed(lambda b=backend: decode_mesh(after, b, resolution=resolution))
            seconds[name]["update"].append(t_update)
            seconds[name]["full"].append(t_full)
            queries[name] = {"update_queries": int(update.grid_queries), "full_queries": int(full.grid_queries)}
    return {
        name: {
            "update_median_s": round(float(np.median(seconds[name]["update"])), 3),
            "full_median_s": round(float(np.median(seconds[name]["full"])), 3),
            **queries[name],
        }
        for name in backends
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first", help="a checkpoint folder or bundled name")
    parser.add_argument("second", help="another one")
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--backend", default="torchscript")
    parser.add_argument("--quick", action="store_true", help="2 repeats, 32³, the sample chair only")
    args = parser.parse_args()
    repeats, resolution = (2, 32) if args.quick else (args.repeats, args.resolution)
    encoder = load_model("default")
    shapes = [("sample-chair", encode_sample(encoder))]
    if not args.quick:
        shapes += edit_targets(encoder, args.data, list(EDIT_SHAPES))
    backends = {
        "first": make_backend(args.backend, model=load_model(args.first), device="cpu"),
        "second": make_backend(args.backend, model=load_model(args.second), device="cpu"),
    }
    report = {
        "checkpoints": {"first": args.first, "second": args.second},
        "backend": args.backend,
        "threads": torch.get_num_threads(),
        "resolution": resolution,
        "repeats": repeats,
        "move": MOVE,
        "rows": [],
    }
    for name, shape in shapes:
        for which, index in edit_picks(shape).items():
            row = {"shape": name, "part": which, "label": str(shape.parts[index].label), "op": "move"}
            report["rows"].append(row | compare_edit(backends, shape, index, repeats, resolution))
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
