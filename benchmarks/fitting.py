"""Feed-forward vs fitted shapes on the real test split: IoU, edit fidelity, ghost, time.

For every real test record of a data cache (``--split train``: the training records):
encode it, fit it (:mod:`splice_neural.fitting`) for ``--seconds``, and measure both
shapes by :func:`splice_neural.fidelity.evaluate_shape` (64³ grid, ``--grid-sample``
points): reconstruction IoU, IoU after the protocol's move / rotate / scale of the
largest part (through the editor's ops), and the ghost after the move; and the 64³
mesh's CD and ACC (×1000, both point sets normalised and aligned by ICP, as the report
measures them) against the record's surface samples, a yardstick that depends on neither
ground-truth grid (``--no-cd`` skips it). Prints JSON per category; ``--pictures DIR``
also renders ground truth, feed-forward and fitted side by side for the named shapes.

    python benchmarks/fitting.py --data CACHE [--seconds 30] [--pictures docs/fitting]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import attrs
import numpy as np
import torch

from splice_backends.hardware import bf16_where_native
from splice_neural.data import RecordDataset, load_canonical
from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.encoding import encode_record
from splice_neural.fidelity import evaluate_shape
from splice_neural.fitting import FitConfig, fit_shape

PICTURED = ("real/chair/partnet_3223", "real/chair/partnet_2320")
#: Surface samples per point set for the mesh CD.
CD_POINTS = 4096


def mesh_distances(backend, shape, record, seed: int = 0) -> dict[str, float]:
    """CD and ACC (×1000, ICP-aligned) of ``shape``'s 64³ mesh against the record's surface samples."""
    from splice_apps.evaluation.report import aligned_metrics, mesh_samples

    truth = np.asarray(record.surface_points, dtype=np.float64)
    truth = truth[np.random.default_rng(seed).permutation(len(truth))[:CD_POINTS]]
    mesh = decode_mesh(shape, backend, resolution=64).mesh
    metrics = aligned_metrics(mesh_samples(mesh, CD_POINTS, seed), truth, n_emd=128, seed=seed)
    return {"cd": metrics["cd"], "acc": metrics["acc"]}


def picture(gt_path: Path, shapes: dict, backend, path: Path) -> None:
    """Ground truth, then each shape decoded at 128³, one camera for the row."""
    import trimesh
    from PIL import Image, ImageDraw

    from splice_neural.render.camera import three_quarter_camera
    from splice_neural.render.picture import render_mesh, save_png

    gt = load_canonical(gt_path)
    meshes = {"ground truth": trimesh.Trimesh(gt.vertices, gt.faces, process=False)}
    meshes |= {name: decode_mesh(shape, backend, resolution=128).mesh for name, shape in shapes.items()}
    bounds = np.array(
        [np.min([m.bounds[0] for m in meshes.values()], 0), np.max([m.bounds[1] for m in meshes.values()], 0)]
    )
    camera = three_quarter_camera(bounds)
    tiles = []
    for name, mesh in meshes.items():
        tile = Image.fromarray(render_mesh(mesh, size=(320, 320), camera=camera))
        ImageDraw.Draw(tile).text((8, 6), name, fill=(20, 20, 20))
        tiles.append(np.asarray(tile))
    save_png(np.concatenate(tiles, axis=1), path)


def _field_value(item: str) -> tuple[str, object]:
    """``"attention_weight=0.01"`` -> ``("attention_weight", 0.01)`` (JSON values; bare words as text)."""
    name, _, text = item.partition("=")
    if name not in attrs.fields_dict(FitConfig):
        raise SystemExit(f"--set {item}: FitConfig has no field {name!r}")
    try:
        return name, json.loads(text)
    except json.JSONDecodeError:
        return name, text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument(
        "--fit-checkpoint",
        default=None,
        help="fit through this checkpoint's decoder (one sharing --checkpoint's encoder, e.g. fast); the "
        "measurements still decode with --checkpoint",
    )
    parser.add_argument("--seconds", type=float, default=30.0, help="fitting budget per shape")
    parser.add_argument("--grid-sample", type=int, default=40000, help="64³ grid points per measurement")
    parser.add_argument("--limit", type=int, default=0, help="at most this many shapes (0 = all)")
    parser.add_argument("--keys", nargs="+", default=None, help="only these records (e.g. partnet_470 psb_65)")
    parser.add_argument(
        "--split",
        choices=("test", "train"),
        default="test",
        help="real shapes of this split (train: how far a fit gets on shapes the network learnt)",
    )
    parser.add_argument(
        "--moved-share", type=float, default=FitConfig().moved_share, help="share of batches with a part moved"
    )
    parser.add_argument(
        "--z-prior-weight", type=float, default=FitConfig().z_prior_weight, help="L2 pull towards the encoder's z"
    )
    parser.add_argument("--truth", choices=("voxels", "surface"), default="voxels", help="see splice_neural.fidelity")
    parser.add_argument("--fit-pose", action="store_true", help="also fit centre offsets and radii changes")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="any other FitConfig field, e.g. --set attention_weight=0.01 --set max_steps=200",
    )
    parser.add_argument("--no-cd", action="store_true", help="skip the mesh CD / ACC (saves a 64³ mesh per state)")
    parser.add_argument("--pictures", type=Path, default=None, help="render GT / feed-forward / fitted here")
    parser.add_argument("--shared-data", type=Path, default=Path("../shared/data"))
    args = parser.parse_args(argv)
    started = time.perf_counter()
    model = load_model(args.checkpoint)
    fit_model = model if args.fit_checkpoint is None else load_model(args.fit_checkpoint)
    # bf16 only where the CPU has the units (emulated bf16 is ~10× slower than fp32)
    bf16 = bf16_where_native(True, torch.device("cpu"))
    backend = make_backend("eager", model=model, device="cpu", autocast_bf16=bf16)
    dataset = RecordDataset(args.data, split=args.split)
    real = [i for i, e in enumerate(dataset.entries) if str(e["key"]).startswith("real/")]
    if args.keys:
        real = [i for i in real if str(dataset.entries[i]["key"]).rsplit("/", 1)[-1] in set(args.keys)]
    if args.limit:
        real = real[: args.limit]
    fields = {
        "seconds": args.seconds,
        "z_prior_weight": args.z_prior_weight,
        "moved_share": args.moved_share,
        "fit_pose": args.fit_pose,
    }
    config = FitConfig(**(fields | dict(_field_value(item) for item in args.set)))  # --set wins
    rows: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for index in real:
        key = str(dataset.entries[index]["key"])
        record = dataset[index]
        shape = encode_record(model, record)
        result = fit_shape(fit_model, shape, record, config)
        category = record.category
        for name, state in (("feed_forward", shape), ("fitted", result.shape)):
            row = evaluate_shape(backend, state, record, grid_sample=args.grid_sample, truth=args.truth)
            if not args.no_cd:
                row |= mesh_distances(backend, state, record)
            rows[category][name].append(row)
        rows[category]["fit_seconds"].append(result.seconds)
        rows[category]["fit_steps"].append(result.steps)
        rows[category]["fit_kept"].append(result.shape.metadata.get("fit_kept") == "fitted")
        judged = result.shape.metadata.get("fit_surface_distance") or result.shape.metadata.get("fit_held_out_loss")
        print(
            f"{key}: {rows[category]['feed_forward'][-1]} -> {rows[category]['fitted'][-1]} "
            f"({result.steps} steps, {result.seconds:.1f} s, kept {result.shape.metadata.get('fit_kept')}, "
            f"{result.shape.metadata.get('fit_judge')} {judged})",
            file=sys.stderr,
            flush=True,
        )
        if args.pictures and key in PICTURED:
            _, category_name, name = key.split("/")
            gt_path = args.shared_data / category_name / "test" / f"{name}.npz"
            picture(
                gt_path, {"feed-forward": shape, "fitted": result.shape}, backend, args.pictures / f"fit_{name}.png"
            )
    summary = {}
    for category, groups in rows.items():
        summary[category] = {
            "shapes": len(groups["fitted"]),
            "fit_seconds_mean": round(float(np.mean(groups["fit_seconds"])), 1),
            "fit_steps_mean": round(float(np.mean(groups["fit_steps"])), 1),
            "fits_kept": int(np.sum(groups["fit_kept"])),
        }
        for name in ("feed_forward", "fitted"):
            summary[category][name] = {
                k: round(float(np.nanmean([r[k] for r in groups[name]])), 4) for k in groups[name][0]
            }
    summary["threads"] = torch.get_num_threads()
    summary["config"] = attrs.asdict(config)
    summary["truth"] = args.truth
    summary["fit_checkpoint"] = args.fit_checkpoint or args.checkpoint or "default"
    summary["seconds"] = round(time.perf_counter() - started, 1)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
