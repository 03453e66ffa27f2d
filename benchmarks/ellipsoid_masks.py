"""Grid masks of part ellipsoids: the expanded quadratic form against a per-sample transform, as one JSON object.

Every mesh asks which grid samples lie within 5 σ of some part (the space it skips,
:mod:`splice_neural.meshing.empty_space`), and every edit update asks it again for the
new shape, plus the edited parts' cores (:mod:`splice_neural.meshing.incremental`).
:func:`splice_neural.meshing.ellipsoid.ellipsoid_box` expands the quadratic form over
the grid's separable axes; the variant it replaced built every sample's point and
transformed it into the part's frame (``transform_box`` below). Measured in one run,
alternating which goes first:

* ``masks_ms``: the skipped-space mask of a shape at each resolution;
* ``mesh_seconds``: a full mesh of the shape (``decode_mesh``, CLI settings) and an edit
  update (one part moved, meshed from the mesh before), each variant in turn;
* ``identical``: both variants give the same masks and the same meshes.

    python benchmarks/ellipsoid_masks.py [--data ../shared/data] [--repeats 5]

Timings are only meaningful on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch

import splice_neural.meshing.ellipsoid as ellipsoid


def transform_box(spec, gaussian, scale: float, margin: float):
    """The previous way: every sample of the bounding box as a point, into the part's frame."""
    radii = scale * gaussian.radii + margin
    rotation = gaussian.rotation
    half = np.sqrt((rotation**2) @ (radii**2))
    lo, step, n = spec.bounds[0], spec.spacing, spec.shape[0]
    first = np.clip(np.floor((gaussian.center - half - lo) / step).astype(int), 0, n - 1)
    last = np.clip(np.ceil((gaussian.center + half - lo) / step).astype(int), 0, n - 1)
    axes = [lo[k] + step[k] * np.arange(first[k], last[k] + 1) for k in range(3)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1) - gaussian.center
    local = points @ rotation / radii
    box = tuple(slice(int(a), int(b) + 1) for a, b in zip(first, last, strict=True))
    return box, np.einsum("...k,...k->...", local, local) <= 1.0


VARIANTS = {"expanded_form": ellipsoid.ellipsoid_box, "per_sample_transform": transform_box}


@contextmanager
def variant(name: str):
    """Make the meshing code use the named mask variant."""
    saved = ellipsoid.ellipsoid_box
    ellipsoid.ellipsoid_box = VARIANTS[name]
    try:
        yield
    finally:
        ellipsoid.ellipsoid_box = saved


def timed(function, repeats: int) -> tuple[float, object]:
    """Median seconds of ``repeats`` calls, and the last result."""
    seconds, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        seconds.append(time.perf_counter() - start)
    return float(np.median(seconds)), result


def measure(shape, backend, repeats: int) -> tuple[dict, bool]:
    """One shape's row, and whether both variants gave the same masks and meshes."""
    from splice_core.editor import Editor
    from splice_neural.decoding import decode_mesh
    from splice_neural.meshing.corner_grid import GridSpec
    from splice_neural.meshing.empty_space import empty_space

    row: dict = {"parts": shape.n_valid, "masks_ms": {}, "mesh_seconds": {}}
    identical = True
    for resolution in (64, 128):
        spec = GridSpec(bounds=(-0.55, 0.55), resolution=resolution)
        masks = {}
        for key in VARIANTS if resolution == 64 else reversed(list(VARIANTS)):
            with variant(key):
                seconds, masks[key] = timed(lambda s=spec: empty_space(s, shape), repeats)
            row["masks_ms"].setdefault(str(resolution), {})[key] = round(seconds * 1000, 2)
        identical &= bool(np.array_equal(*masks.values()))
    editor = Editor(shape)
    editor.apply("move", parts=int(shape.valid_indices[0]), offset=(0.03, 0.0, -0.02))
    edited = editor.shape
    grids = {}
    for round_ in range(2):
        for key in VARIANTS if round_ == 0 else reversed(list(VARIANTS)):
            with variant(key):
                full, before = timed(lambda: decode_mesh(shape, backend, resolution=64), 2)
                update = {"previous": before, "previous_shape": shape}
                edit, after = timed(lambda u=update: decode_mesh(edited, backend, 64, **u), 3)
                big, _ = timed(lambda: decode_mesh(shape, backend, resolution=128), 1)
            times = row["mesh_seconds"].setdefault(key, {"full_64": [], "edit_64": [], "full_128": []})
            times["full_64"].append(round(full, 3))
            times["edit_64"].append(round(edit, 3))
            times["full_128"].append(round(big, 3))
            grids[key] = after.grid.volume
    identical &= bool(np.array_equal(*grids.values()))
    return row, identical


def main() -> None:
    from splice_neural.decoding import load_model, make_backend
    from splice_neural.encoding import encode_file
    from splice_neural.samples import encode_sample

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--backend", default="torchscript")
    args = parser.parse_args()

    model = load_model()
    backend = make_backend(args.backend, model, precision="auto")
    shapes = {"sample-chair": encode_sample(model)}
    real = Path(args.data) / "chair" / "test" / "partnet_2320.npz"
    if real.exists():
        shapes["partnet_2320"] = encode_file(model, real)
    report: dict = {"threads": torch.get_num_threads(), "backend": f"{backend.name}_{backend.precision}", "shapes": {}}
    identical = True
    for name, shape in shapes.items():
        report["shapes"][name], same = measure(shape, backend, args.repeats)
        identical &= same
    report["identical"] = identical
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
