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
shape's, before and after refinement.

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
from splice_neural.metrics import chamfer_distance_x1000, normalize_points
from splice_neural.metrics.iou import iou
from splice_ops.scale import scale_gaussian_world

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


# --- metrics -----------------------------------------------------------------------------


def pairwise_chamfer_x1000(a: Sequence[np.ndarray], b: Sequence[np.ndarray], normalize: bool = True) -> np.ndarray:
    """(len(a), len(b)) Chamfer distances ×1000, each cloud normalised (centroid, unit largest side) first."""
    prep = (lambda p: normalize_points(p)[0]) if normalize else np.asarray
    a = [prep(p) for p in a]
    b = [prep(p) for p in b]
    return np.array([[chamfer_distance_x1000(x, y) for y in b] for x in a])


def mmd_cov_cd(samples: Sequence[np.ndarray], references: Sequence[np.ndarray], normalize: bool = True) -> dict:
    """MMD-CD and COV-CD of generated point clouds against reference clouds (Achlioptas et al.).

    MMD: mean over references of the CD to the closest sample (×1000, lower is better).
    COV: fraction of references that are the closest reference of at least one sample.
    """
    distances = pairwise_chamfer_x1000(samples, references, normalize)
    return {
        "mmd_cd_x1000": float(distances.min(axis=0).mean()),
        "cov_cd": float(len(set(distances.argmin(axis=1).tolist())) / len(references)),
        "samples": len(samples),
        "references": len(references),
    }


# --- experiments -----------------------------------------------------------------------


def stretch_edit(shape: PartShape, stretch: float = 2.0, squash: float = 0.6) -> PartShape:
    """The paper's extreme edit: part centres stretched ×``stretch`` along x about the shape's
    mean centre, and each part scaled ×``squash`` along world y and z about its own centre."""
    valid = [i for i in shape.valid_indices]
    middle = np.mean([shape.parts[i].g.center for i in valid], axis=0)
    factors = np.array([1.0, squash, squash])
    replacements = {}
    for i in valid:
        g = shape.parts[i].g
        g = scale_gaussian_world(g, factors, g.center)
        moved = middle + np.array([stretch, 1.0, 1.0]) * (g.center - middle)
        replacements[i] = shape.parts[i].with_pose(g.translated(moved - g.center))
    return shape.replace_parts(replacements)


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


def mesh_fragments(mesh: Any) -> dict[str, float]:
    """Connected components of a mesh and the share of its area outside the largest one."""
    import trimesh

    if len(mesh.faces) == 0:
        return {"components": 0, "stray_area_fraction": float("nan")}
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(mesh.faces))
    area = np.bincount(labels, weights=mesh.area_faces)
    return {"components": int(len(area)), "stray_area_fraction": float(1.0 - area.max() / area.sum())}


def real_quality(
    model: DiffusionModel, backend: Any, data: Path, n_generate: int, n_extreme: int, resolution: int, seed: int = 0
) -> dict[str, Any]:
    """Generation quality against the real test split, and the extreme edit on real test shapes."""
    from splice_neural.data.record_dataset import RecordDataset
    from splice_neural.data.sources import is_procedural
    from splice_neural.encoding import encode_record
    from splice_neural.metrics.sampling import sample_surface

    n_points = 2048
    rng = np.random.default_rng(seed)

    def record_points(record: Any) -> np.ndarray:
        pts = np.asarray(record.surface_points, np.float64)
        return pts[rng.choice(len(pts), min(n_points, len(pts)), replace=False)]

    def shape_points(shape: PartShape) -> tuple[np.ndarray, Any]:
        if shape.n_valid == 0:  # a generation may end with no valid part
            return None, None
        mesh = decode_mesh_grid(backend, shape, resolution)[0]
        if len(mesh.faces) == 0:
            return None, mesh
        return sample_surface(mesh, n_points, seed), mesh

    test = [r for r in RecordDataset(data, split="test") if not is_procedural(r.source)]
    train = [r for r in RecordDataset(data, split="train") if not is_procedural(r.source)]
    references = [record_points(r) for r in test]
    encoded = [encode_record(backend.model, r) for r in test]
    start = time.perf_counter()
    generated = generate_shapes(model, n=n_generate, seed=seed, steps=100)
    gen_seconds = time.perf_counter() - start
    generated_points = [p for p in (shape_points(s)[0] for s in generated) if p is not None]
    autoencoded_points = [p for p in (shape_points(s)[0] for s in encoded) if p is not None]
    train_points = [record_points(r) for r in rng.permutation(np.array(train, dtype=object))[:n_generate]]
    out: dict[str, Any] = {
        "references": f"{len(test)} real test shapes (ground-truth surface samples, {n_points} points)",
        "generated": mmd_cov_cd(generated_points, references)
        | {"parts_mean": float(np.mean([s.n_valid for s in generated])), "seconds_total": round(gen_seconds, 2),
           "empty": len(generated) - len(generated_points)},
        "real_train_split": mmd_cov_cd(train_points, references),
        "autoencoded_test_shapes": mmd_cov_cd(autoencoded_points, references),
    }

    rows = []
    fitting = [shape for shape in encoded if shape.n_valid <= model.config.max_parts]
    for k, shape in enumerate(fitting[:n_extreme]):
        edited = stretch_edit(shape)
        refined = refine_shape(model, edited, t=100, keep_positions=True, seed=seed + k)
        results = {name: decode_mesh_grid(backend, s, resolution) for name, s in
                   (("original", shape), ("edited", edited), ("refined", refined))}
        row = {}
        for name in ("edited", "refined"):
            mesh, occupied = results[name]
            row[name] = mesh_fragments(mesh) | {"iou_to_unstretched": iou(occupied, results["original"][1])}
        row["original"] = mesh_fragments(results["original"][0])
        rows.append(row)
    summary = {}
    for name in ("original", "edited", "refined"):
        summary[name] = {key: float(np.nanmean([r[name][key] for r in rows])) for key in rows[0][name]}
    out["extreme_edit_real"] = {"shapes": len(rows), "stretch": 2.0, "squash": 0.6, "t": 100, "mean": summary}
    return out


def decode_mesh_grid(backend: Any, shape: PartShape, resolution: int) -> tuple[Any, np.ndarray]:
    from splice_neural.decoding import decode_mesh

    result = decode_mesh(shape, backend, resolution=resolution)
    return result.mesh, result.grid.volume > 0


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
