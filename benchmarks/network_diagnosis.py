"""Why the network does not decode what it was given: the evidence, printed as JSON.

Four measurements, each a question from the network issue:

* ``augmentation`` — how often training shows the decoder a part rotated relative to
  the rest of its shape, and by how much (sampled from the training augmentation).
* ``thin_parts`` — how much of each part survives its encoder grid: the part's
  thinnest side in part-grid voxels, and the share of its fine occupancy cells whose
  centre lands in an occupied part-grid voxel (training split of a data cache).
* ``accuracy`` — the checkpoint's occupancy accuracy on uniform points and on
  near-surface points (σ = 0.02), on training records.
* ``pose_input`` — what the decoder gets of a rotation: the change in each part's
  embedding ``h`` when its Gaussian turns 30° / 90°, against the change when it moves
  by one radius (if turning barely moves ``h``, the decoder cannot turn the geometry).

    python benchmarks/network_diagnosis.py --data CACHE [--checkpoint DIR] [--records 24]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from splice_core.geometry import axis_angle_to_matrix
from splice_neural.data import RecordDataset
from splice_neural.data.record_query import occupancy_at
from splice_neural.decoding import load_model
from splice_neural.fidelity import decode_record, record_tensors
from splice_neural.train.augment import sample_edit_plan
from splice_neural.train.config import AugmentConfig
from splice_neural.train.targets import PART_CUBE_SIDE


def augmentation_stats(config: AugmentConfig, samples: int = 20000, parts: int = 8, seed: int = 0) -> dict:
    """Share of part slots turned relative to their shape's global transform, and the angles."""
    rng = np.random.default_rng(seed)
    centroids = rng.uniform(-0.3, 0.3, size=(parts, 3))
    angles, slots, globally = [], 0, 0
    for _ in range(samples):
        plan = sample_edit_plan(rng, centroids, config)
        linear = plan.part_transforms[:, :3, :3]
        reference = linear[~plan.edited][0] if (~plan.edited).any() else np.eye(3)
        globally += not np.allclose(reference / np.cbrt(np.linalg.det(reference)), np.eye(3), atol=1e-9)
        for matrix in linear:
            relative = (matrix / np.cbrt(np.linalg.det(matrix))) @ np.linalg.inv(
                reference / np.cbrt(np.linalg.det(reference))
            )
            cos = np.clip((np.trace(relative) - 1) / 2, -1, 1)
            angles.append(np.degrees(np.arccos(cos)))
            slots += 1
    angles = np.array(angles)
    turned = angles[angles > 1.0]
    return {
        "part_rotate_prob": config.part_rotate_prob,
        "rotate_max_degrees": float(np.degrees(config.rotate_max_angle)),
        "parts_turned_share": float(len(turned) / slots),
        "turned_median_degrees": float(np.median(turned)) if len(turned) else 0.0,
        "parts_turned_over_45_share": float((angles > 45).mean()),
        "samples_rotated_globally_share": float(globally / samples),
    }


def thin_part_stats(dataset: RecordDataset, indices: list[int]) -> dict:
    """Per part: thinnest side of its occupied fine cells in part-grid voxels, and survival."""
    thinnest, survival, labels = [], [], []
    for index in indices:
        record = dataset[index]
        grids = np.asarray(record.occupancy_grids)
        res = np.asarray(record.part_voxels).shape[-1]
        lo, hi = np.asarray(record.occupancy_bounds)
        cell = (hi - lo) / grids.shape[-1]
        part_voxel = PART_CUBE_SIDE / res
        for p in range(len(grids)):
            idx = np.argwhere(grids[p])
            if len(idx) == 0:
                continue
            extent = (idx.max(axis=0) - idx.min(axis=0) + 1) * cell
            thinnest.append(float(extent.min() / part_voxel))
            centres = lo + (idx + 0.5) * cell
            local = (centres - (np.asarray(record.part_centroids[p]) - PART_CUBE_SIDE / 2)) / part_voxel
            voxel = np.floor(local).astype(int)
            inside = np.all((voxel >= 0) & (voxel < res), axis=1)
            hit = np.zeros(len(voxel), bool)
            v = voxel[inside]
            hit[inside] = np.asarray(record.part_voxels[p])[v[:, 0], v[:, 1], v[:, 2]]
            survival.append(float(hit.mean()))
            labels.append(str(record.part_labels[p]))
    thinnest, survival = np.array(thinnest), np.array(survival)
    return {
        "parts": int(len(thinnest)),
        "part_grid_voxel": PART_CUBE_SIDE / res,
        "thinnest_side_voxels_median": float(np.median(thinnest)),
        "share_thinner_than_1_voxel": float((thinnest < 1).mean()),
        "share_thinner_than_2_voxels": float((thinnest < 2).mean()),
        "fine_cells_in_occupied_part_voxel_median": float(np.median(survival)),
        "share_parts_under_half_surviving": float((survival < 0.5).mean()),
    }


def accuracy_stats(model, dataset: RecordDataset, indices: list[int], n: int = 4096, seed: int = 0) -> dict:
    """Occupancy accuracy on uniform and on near-surface points."""
    rng = np.random.default_rng(seed)
    uniform_acc, surface_acc, surface_inside = [], [], []
    for index in indices:
        record = dataset[index]
        lo, hi = np.asarray(record.occupancy_bounds)
        uniform = rng.uniform(lo, hi, size=(n, 3))
        chosen = rng.choice(len(record.surface_points), n)
        surface = np.asarray(record.surface_points)[chosen] + rng.normal(0, 0.02, size=(n, 3))
        for points, out in ((uniform, uniform_acc), (surface, surface_acc)):
            truth, _ = occupancy_at(record, points)
            decoded = decode_record(model, record, points.astype(np.float32), bf16=True) > 0
            out.append(float((decoded == truth).mean()))
            if out is surface_acc:
                surface_inside.append(float(truth.mean()))
    return {
        "uniform_accuracy": float(np.mean(uniform_acc)),
        "near_surface_accuracy": float(np.mean(surface_acc)),
        "near_surface_inside_share": float(np.mean(surface_inside)),
    }


@torch.no_grad()
def pose_input_stats(model, dataset: RecordDataset, indices: list[int]) -> dict:
    """Relative change of a part's embedding ``h`` under a turn vs under a one-radius move."""
    ratios = {"turn30": [], "turn90": [], "move_1_radius": []}
    for index in indices:
        record = dataset[index]
        voxels, centroids, valid = record_tensors(record, torch.device("cpu"))
        z, g = model.encode(voxels.float(), centroids, valid)
        h = model.embed(z, g, valid)[0, :, : model.config.embed_dim]
        for p in range(g.shape[1]):
            for key in ratios:
                edited = g.clone()
                if key == "move_1_radius":
                    edited[0, p, 0] += edited[0, p, 3:6].max()
                else:
                    degrees = 30.0 if key == "turn30" else 90.0
                    turn = torch.as_tensor(
                        axis_angle_to_matrix(np.array([1.0, 0, 0]), np.radians(degrees)), dtype=g.dtype
                    )
                    rotation = edited[0, p, 6:15].reshape(3, 3)
                    edited[0, p, 6:15] = (turn @ rotation).reshape(9)
                h_edit = model.embed(z, edited, valid)[0, p, : model.config.embed_dim]
                ratios[key].append(float((h_edit - h[p]).norm() / h[p].norm().clamp_min(1e-9)))
    return {f"{key}_relative_change_median": float(np.median(v)) for key, v in ratios.items()}


def target_floor(dataset: RecordDataset, shared_data: Path, resolution: int = 128, limit: int = 13) -> dict:
    """CD ×1000 of the training targets themselves against the ground-truth mesh.

    The target of each real test record is sampled on a ``resolution``³ grid twice: by
    the nearest occupancy cell (the 64³ staircase every network so far learned) and by
    the signed distance grids (sub-voxel); each is meshed with marching cubes and
    compared with the real mesh by the evaluation protocol (normalise, ICP, CD).
    """
    from skimage.measure import marching_cubes

    from splice_neural.data import load_canonical
    from splice_neural.metrics import compare_meshes

    lo, hi = np.asarray(dataset[0].occupancy_bounds)[:, 0]
    axis = np.linspace(lo, hi, resolution)
    points = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    spacing = (hi - lo) / (resolution - 1)
    rows = {"voxel": [], "subvoxel": []}
    real = [i for i, e in enumerate(dataset.entries) if str(e["key"]).startswith("real/")][:limit]
    for index in real:
        record = dataset[index]
        _, category, name = str(dataset.entries[index]["key"]).split("/")
        gt = load_canonical(shared_data / category / "test" / f"{name}.npz")
        for kind, use_distance in (("voxel", False), ("subvoxel", True)):
            occ, _ = occupancy_at(record, points, use_distance=use_distance)
            volume = np.pad(occ.reshape((resolution,) * 3).astype(np.float32), 1)
            verts, faces, _, _ = marching_cubes(volume, level=0.5)
            verts = (verts - 1.0) * spacing + lo
            rows[kind].append(compare_meshes((verts, faces), (gt.vertices, gt.faces))["cd"])
    return {f"{kind}_target_cd_median": float(np.median(values)) for kind, values in rows.items() if values} | {
        "shapes": len(real),
        "resolution": resolution,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="prepared data cache")
    parser.add_argument("--checkpoint", default=None, help="checkpoint (default: bundled)")
    parser.add_argument("--records", type=int, default=24, help="training records to measure (spread over the set)")
    parser.add_argument(
        "--distance-data",
        default=None,
        help="a cache prepared with --distance-grids: also measure the targets' own floor on its real test shapes",
    )
    parser.add_argument("--shared-data", type=Path, default=Path("../shared/data"), help="the real meshes")
    args = parser.parse_args(argv)
    torch.set_num_threads(max(1, torch.get_num_threads()))
    start = time.perf_counter()
    model = load_model(args.checkpoint)
    train = RecordDataset(args.data, split="train")
    indices = list(np.linspace(0, len(train) - 1, min(args.records, len(train))).astype(int))
    out = {
        "augmentation": augmentation_stats(AugmentConfig()),
        "augmentation_paper_rotation": augmentation_stats(
            AugmentConfig(part_rotate_prob=0.5, rotate_max_angle=np.pi / 4)
        ),
        "thin_parts": thin_part_stats(train, indices),
        "accuracy": accuracy_stats(model, train, indices[:12]),
        "pose_input": pose_input_stats(model, train, indices[:8]),
        "records": len(indices),
    }
    if args.distance_data:
        out["target_floor"] = target_floor(RecordDataset(args.distance_data, split="test"), args.shared_data)
    out["seconds"] = round(time.perf_counter() - start, 1)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
