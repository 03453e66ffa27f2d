"""The decoder's code at a git revision against the working tree's, same weights, one process (one JSON object).

A change to how the decoder computes (not what it computes) is checked here: the
attention, coordinate-encoding and decoder modules of ``--base``
(``splice_neural/model/attention.py``, ``coordinate_encoding.py`` and ``decoder.py``, read
with ``git show``) are imported beside the working tree's, built
with the same configuration and weights, and run alternately:

* agreement: the largest logit and attention difference on real query points, and the
  signs that differ on every query of a 64³ decode (float32 noise only is expected: a
  relative change of one ulp in the points moves these logits by ~4e-4);
* decoder: points per second of one TorchScript call on 8192 query points that a 128³
  decode of the shape asked for, median of ``--repeats``;
* meshes: full decode at 64³ and 128³, and the update after moving the smallest and the
  largest part at 64³, TorchScript, medians of ``--repeats`` alternating, with queries.

Shapes: the bundled sample chair and the real test chairs partnet_3223 (11 parts) and
partnet_2320 (19), encoded by the default checkpoint.

    python benchmarks/decoder_revisions.py --base 14d1d47 [--checkpoint fast] [--repeats 7]

Timings are only meaningful on a quiet machine; compare the two columns of one run.
"""

from __future__ import annotations

import argparse
import copy
import importlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from meshing import edit_picks, edit_targets, edited, timed_alternately

from splice_backends.hardware import cpu_description
from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.model.part_embedding import split_gaussian
from splice_neural.samples import encode_sample

REPOSITORY = Path(__file__).resolve().parents[1]
#: The modules read at the base revision (the rest of the package is the working tree's).
MODULES = ("attention", "coordinate_encoding", "decoder")
EDIT_SHAPES = ("partnet_3223", "partnet_2320")
CALL_POINTS = 8192


def base_decoder_class(revision: str, folder: Path):
    """``OccupancyDecoder`` as the files of ``revision`` define it, importable as ``base_model``."""
    package = folder / "base_model"
    package.mkdir()
    (package / "__init__.py").write_text("")
    for name in MODULES:
        source = subprocess.run(
            ["git", "show", f"{revision}:splice_neural/model/{name}.py"],
            cwd=REPOSITORY,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        for module in MODULES:
            source = source.replace(f"splice_neural.model.{module}", f"base_model.{module}")
        (package / f"{name}.py").write_text(source)
    sys.path.insert(0, str(folder))
    return importlib.import_module("base_model.decoder").OccupancyDecoder


def with_decoder(model, decoder_class):
    """A copy of ``model`` whose decoder is ``decoder_class`` holding the same weights."""
    other = copy.deepcopy(model)
    decoder = decoder_class(model.config)
    decoder.load_state_dict(model.decoder.state_dict())
    other.decoder = decoder.eval()
    return other


def query_points(backend, shape, count: int) -> torch.Tensor:
    """(1, count, 3): a seeded sample of the points a 128³ decode of ``shape`` queried."""
    asked = []
    decode = backend._decode_tensors
    backend._decode_tensors = lambda h, valid, points: asked.append(points[0].clone()) or decode(h, valid, points)
    try:
        decode_mesh(shape, backend, resolution=128)
    finally:
        backend._decode_tensors = decode
    points = torch.cat(asked)
    pick = torch.randperm(len(points), generator=torch.Generator().manual_seed(0))[:count]
    return points[pick.sort().values][None]


def agreement(models: dict, backends: dict, shape) -> dict:
    h = backends["working"].embed(shape).h
    valid = torch.ones(1, h.shape[1], dtype=torch.bool)
    points = query_points(backends["working"], shape, CALL_POINTS)
    with torch.inference_mode():
        (base_logits, base_attention), (logits, attention) = (
            models[name].decode(h, valid, points, backends[name].attention_parts) for name in ("base", "working")
        )
    grids = {name: decode_mesh(shape, backend, resolution=64).grid for name, backend in backends.items()}
    both = grids["base"].evaluated & grids["working"].evaluated
    flips = (grids["base"].volume[both] > 0) != (grids["working"].volume[both] > 0)
    return {
        "max_logit_difference": float((base_logits - logits).abs().max()),
        "max_attention_difference": float((base_attention - attention).abs().max()),
        "sign_flips_64": int(flips.sum()),
        "samples_compared_64": int(both.sum()),
    }


def decoder_speed(backends: dict, shape, repeats: int) -> dict:
    embedding = backends["working"].embed(shape)
    valid = torch.ones(1, embedding.h.shape[1], dtype=torch.bool)
    points = query_points(backends["working"], shape, CALL_POINTS)
    seconds = {name: [] for name in backends}
    with torch.inference_mode():
        for _ in range(3):
            for backend in backends.values():
                backend._decode_tensors(embedding.h, valid, points)
        for _ in range(repeats):
            for name, backend in backends.items():
                start = time.perf_counter()
                backend._decode_tensors(embedding.h, valid, points)
                seconds[name].append(time.perf_counter() - start)
    return {name: round(CALL_POINTS / float(np.median(s))) for name, s in seconds.items()}


def meshes(backends: dict, shape, repeats: int) -> dict:
    rows = {}
    for resolution in (64, 128):
        rows[f"full_{resolution}"], _ = timed_alternately(
            backends, lambda _n, b, r=resolution: decode_mesh(shape, b, resolution=r), repeats
        )
    before = {name: decode_mesh(shape, backend, resolution=64) for name, backend in backends.items()}
    for which, index in edit_picks(shape).items():
        if which not in ("smallest", "largest"):
            continue
        after = edited(shape, index, "move")
        rows[f"move_{which}_64"], _ = timed_alternately(
            backends,
            lambda n, b, a=after: decode_mesh(a, b, resolution=64, previous=before[n], previous_shape=shape),
            repeats,
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="git revision whose decoder code is compared")
    parser.add_argument("--checkpoint", default="fast")
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--quick", action="store_true", help="2 repeats, the sample chair only")
    args = parser.parse_args()
    repeats = 2 if args.quick else args.repeats
    encoder = load_model("default")
    shapes = [("sample-chair", encode_sample(encoder))]
    if not args.quick:
        shapes += edit_targets(encoder, args.data, list(EDIT_SHAPES))
    working = load_model(args.checkpoint).eval()
    with tempfile.TemporaryDirectory() as folder:
        models = {"base": with_decoder(working, base_decoder_class(args.base, Path(folder))), "working": working}
        backends = {name: make_backend("torchscript", model=model, device="cpu") for name, model in models.items()}
        report = {
            "base": args.base,
            "checkpoint": args.checkpoint,
            "threads": torch.get_num_threads(),
            "cpu": cpu_description(),
            "repeats": repeats,
            "shapes": [],
        }
        for name, shape in shapes:
            _, g = split_gaussian(backends["working"].embed(shape).h, working.decoder.embed_dim)
            row = {"shape": name, "parts": int(g.shape[1])}
            row["agreement"] = agreement(models, backends, shape)
            row["decoder_points_per_second"] = decoder_speed(backends, shape, 3 * repeats)
            row["meshes"] = meshes(backends, shape, repeats)
            report["shapes"].append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
