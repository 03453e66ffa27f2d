"""Diffusion model speed on this CPU, plus the paper's extreme-edit and MMD/COV-CD experiments.

Prints one JSON object: seconds per ``refine`` (t=100 + 100 denoising steps, the paper's
setting; and a 20-step DDIM variant), seconds per random generation (100 DDIM steps, and
the paper's 1000 DDPM steps), each the median of ``--repeats`` runs in this process. With
``--checkpoint DIR`` the trained model is timed; without, a randomly initialised model
of the default architecture (``--tiny`` for the test-size one), since speed depends on
the architecture only. The machines are shared; compare numbers from one run.

``--quality`` also runs :func:`extreme_edit_experiment` and :func:`generation_quality`
on synthetic box chairs, using :func:`ellipsoid_point_cloud` as the stand-in for the
decoder (it sees the poses only, not ``z``).

``--real DATA`` runs them for real: shapes are decoded with the SPLICE checkpoint
(``--decoder``, default the bundled one) and meshed, and the references are the real
test split of the prepared dataset ``DATA`` (ground-truth surface samples). Beside the
generated set it scores two reference sets through the same metric, so the numbers
have a scale: the real *train* split (what a perfect generator of the data would get)
and the test shapes encoded and decoded by the autoencoder (the decoder's own floor).
The extreme edit on the real test shapes also counts connected components of the
meshes (floating fragments) and the IoU of the decoded occupancy to the un-stretched
shape's, before and after refinement. The real measurements, the set metrics and the
stretch edit live in :mod:`splice_apps.evaluation.diffusion_eval`; ``splice eval
--diffusion DIR --data DATA --out OUTDIR`` runs all of them (plus refine of unedited
shapes, completion and a picture) and writes JSON, markdown and PNG.

    python benchmarks/diffusion.py [--checkpoint DIR] [--tiny] [--repeats 3] [--threads N] [--quality]
    python benchmarks/diffusion.py --checkpoint DIR --real cache/data [--decoder DIR] [--generate 16]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from splice_apps.evaluation.decoded_shapes import ShapeDecoder
from splice_apps.evaluation.diffusion_eval import (
    DiffusionEvalConfig,
    extreme_edit_metrics,
    generation_metrics,
    load_real_shapes,
    stretch_edit,
)
from splice_apps.evaluation.set_metrics import mmd_cov_cd, pairwise_chamfer_x1000
from splice_core.geometry import ENDPOINT_RADIUS
from splice_core.shape import PartShape
from splice_neural.diffusion import (
    DiffusionConfig,
    DiffusionModel,
    generate_shapes,
    load_diffusion,
    refine_shape,
)
from splice_neural.diffusion.synthetic_part_sets import random_box_chairs

#: Turns a shape into a point cloud (N, 3), e.g. decode + mesh + sample surface.
PointCloudFn = Callable[[PartShape], np.ndarray]


# --- stand-in decoder ------------------------------------------------------------------


def ellipsoid_point_cloud(shape: PartShape, n_points: int = 2048, seed: int = 0) -> np.ndarray:
    """Points on the valid parts' ellipsoids (at ``ENDPOINT_RADIUS`` σ), area-weighted roughly
    by ``r0 r1 + r1 r2 + r0 r2``: a decoder-free stand-in that measures pose structure only.

    Returns:
        (n_points, 3) float64.
    """
    rng = np.random.default_rng(seed)
    parts = [p for p in shape.parts if p.valid]
    radii = np.array([p.g.radii for p in parts]) * ENDPOINT_RADIUS
    weights = radii[:, 0] * radii[:, 1] + radii[:, 1] * radii[:, 2] + radii[:, 0] * radii[:, 2]
    owner = rng.choice(len(parts), size=n_points, p=weights / weights.sum())
    directions = rng.standard_normal((n_points, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    points = np.empty((n_points, 3))
    for k, part in enumerate(parts):
        mask = owner == k
        points[mask] = part.g.center + (directions[mask] * radii[k]) @ part.g.rotation.T
    return points


# --- experiments -----------------------------------------------------------------------


def extreme_edit_experiment(
    model: DiffusionModel,
    shapes: Sequence[PartShape],
    to_points: PointCloudFn,
    references: Sequence[PartShape] | None = None,
    stretch: float = 2.0,
    squash: float = 0.6,
    t: int = 100,
    steps: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Supplementary "Additional Evaluation under Extreme Editing", made quantitative.

    Each shape gets :func:`stretch_edit`; it is then refined with every part position held
    (``keep_positions``, so the model cannot simply restore the original). Both sets are
    compared with the reference set (default: the unedited shapes): MMD/COV-CD, and the
    mean CD of each edited shape to its nearest reference ("plausibility", lower is better).
    """
    references = list(shapes) if references is None else list(references)
    edited = [stretch_edit(shape, stretch, squash) for shape in shapes]
    refined = [
        refine_shape(model, shape, t=t, steps=steps, keep_positions=True, seed=seed + k)
        for k, shape in enumerate(edited)
    ]
    ref_clouds = [to_points(shape) for shape in references]
    result: dict[str, Any] = {"shapes": len(shapes), "stretch": stretch, "squash": squash, "t": t}
    for name, group in (("edited", edited), ("refined", refined)):
        clouds = [to_points(shape) for shape in group]
        distances = pairwise_chamfer_x1000(clouds, ref_clouds)
        result[name] = {**mmd_cov_cd(clouds, ref_clouds), "nearest_cd_x1000": float(distances.min(axis=1).mean())}
    return result


def generation_quality(
    model: DiffusionModel,
    references: Sequence[PartShape],
    to_points: PointCloudFn,
    n: int | None = None,
    seed: int = 0,
    steps: int = 100,
) -> dict[str, Any]:
    """MMD/COV-CD of ``n`` random generations (default ``len(references)``) against ``references``."""
    generated = generate_shapes(model, n=n or len(references), seed=seed, steps=steps)
    parts = [shape.n_valid for shape in generated]
    quality = mmd_cov_cd([to_points(s) for s in generated], [to_points(s) for s in references])
    return {**quality, "parts_mean": float(np.mean(parts)), "parts_min": min(parts), "parts_max": max(parts)}


# --- timing ------------------------------------------------------------------------------


def _median_seconds(run: Callable[[], Any], repeats: int) -> float:
    run()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return round(statistics.median(times), 4)


def timings(model: DiffusionModel, shape: PartShape, repeats: int = 3) -> dict[str, float]:
    """Median seconds of the interactive operations on one shape."""
    return {
        "refine_t100_100steps_s": _median_seconds(lambda: refine_shape(model, shape, t=100), repeats),
        "refine_t100_20steps_s": _median_seconds(lambda: refine_shape(model, shape, t=100, steps=20), repeats),
        "refine_keep_positions_s": _median_seconds(
            lambda: refine_shape(model, shape, t=100, keep_positions=True), repeats
        ),
        "generate_1_ddim100_s": _median_seconds(lambda: generate_shapes(model, n=1, steps=100), repeats),
        "generate_8_ddim100_s": _median_seconds(lambda: generate_shapes(model, n=8, steps=100), repeats),
        "generate_1_ddpm1000_s": _median_seconds(lambda: generate_shapes(model, n=1, steps=1000, eta=1.0), 1),
    }


def real_quality(
    model: DiffusionModel, backend: Any, data: Path, n_generate: int, n_extreme: int, resolution: int, seed: int = 0
) -> dict[str, Any]:
    """Generation quality against the real test split (per category for a conditioned model,
    with the train-split and autoencoded references) and the extreme edit on real test shapes,
    measured by :mod:`splice_apps.evaluation.diffusion_eval`."""
    config = DiffusionEvalConfig(n_generate=n_generate, resolution=resolution, seed=seed)
    decoder = ShapeDecoder(backend, resolution)
    test = load_real_shapes(data, "test", backend.model)
    train = load_real_shapes(data, "train", backend.model)
    fitting = [s.shape for s in test if 0 < s.shape.n_valid <= model.config.max_parts]
    return {
        "references": f"{len(test)} real test shapes (ground-truth surface samples, {config.n_points} points)",
        "generation": generation_metrics(model, decoder, test, train, config),
        "extreme_edit_real": extreme_edit_metrics(model, decoder, fitting[:n_extreme], seed=seed),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, help="trained diffusion checkpoint (default: random weights)")
    parser.add_argument("--tiny", action="store_true", help="without --checkpoint: a test-size random model")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, help="torch.set_num_threads")
    parser.add_argument("--quality", action="store_true", help="also run the extreme-edit and MMD/COV experiments")
    parser.add_argument("--quality-shapes", type=int, default=32)
    parser.add_argument("--real", type=Path, help="prepared dataset: score against its real test split")
    parser.add_argument("--decoder", type=Path, help="SPLICE checkpoint that decodes shapes (default: bundled)")
    parser.add_argument("--generate", type=int, default=16, help="with --real: shapes to generate")
    parser.add_argument("--extreme", type=int, default=8, help="with --real: real test shapes to stretch")
    parser.add_argument("--resolution", type=int, default=64, help="with --real: meshing resolution")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.checkpoint is not None:
        model, source = load_diffusion(args.checkpoint), str(args.checkpoint)
    else:
        config = (
            DiffusionConfig(latent_dim=8, max_parts=12, width=32, layers=2, heads=4) if args.tiny else DiffusionConfig()
        )
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(0)
            model, source = DiffusionModel(config).eval(), "random weights"
    shapes = random_box_chairs(max(args.quality_shapes, 1), latent_dim=model.config.latent_dim, seed=123)
    report: dict[str, Any] = {
        "model": source,
        "config": model.config.to_dict(),
        "parameters": sum(p.numel() for p in model.parameters()),
        "torch_threads": torch.get_num_threads(),
        "parts_in_timed_shape": shapes[0].n_valid,
        "timings": timings(model, shapes[0], args.repeats),
    }
    if args.quality:
        report["extreme_edit"] = extreme_edit_experiment(model, shapes, ellipsoid_point_cloud)
        report["generation"] = generation_quality(model, shapes, ellipsoid_point_cloud)
    if args.real is not None:
        from splice_neural.decoding import load_model, make_backend

        backend = make_backend("eager", model=load_model(args.decoder), device="cpu", autocast_bf16=True)
        report["real"] = real_quality(model, backend, args.real, args.generate, args.extreme, args.resolution)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
