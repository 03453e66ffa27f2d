"""Preprocess shapes once into a cached dataset folder (read it with RecordDataset).

Layout::

    <out_dir>/manifest.json          format, version, config, shapes[], failed[]
    <out_dir>/records/<key>.npz      one TrainingRecord per shape (see record.py)

Each ``shapes`` entry: ``key``, ``file`` (relative to ``out_dir``), ``category``,
``split``, ``source``, ``n_parts``, ``seconds`` (preprocessing time). Preparation is
resumable: items already in the manifest (with their file present) are skipped, and the
manifest is rewritten atomically after every shape.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import time
import zlib
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.json_file import read_json
from splice_neural.data.record import build_record, save_record
from splice_neural.data.sources import ShapeItem
from splice_neural.data.winding_igl import resolve_engine

MANIFEST = "manifest.json"
FORMAT_NAME = "splice.dataset"
FORMAT_VERSION = 1


def prepare_dataset(
    sources: Iterable[ShapeItem],
    out_dir: str | Path,
    voxel_resolution: int = 32,
    occupancy_resolution: int = 64,
    n_surface: int = 8192,
    seed: int = 0,
    method: str = "auto",
    progress: bool = True,
    workers: int = 1,
    distance_grids: bool = False,
    winding_engine: str = "auto",
) -> dict[str, Any]:
    """Build and store a :class:`TrainingRecord` for every item not done yet.

    Args:
        sources: items from :func:`~.sources.real_items` / :func:`~.sources.procedural_items`.
        out_dir: dataset folder (created if needed).
        voxel_resolution, occupancy_resolution, n_surface, method: passed to
            :func:`build_record`; they must match an existing manifest's config.
        seed: base seed; each shape's generator is seeded by ``(seed, crc32(key))`` so
            results do not depend on order, resumption or the number of workers.
        workers: processes building records in parallel (each item's ``load`` must be
            picklable, as the built-in sources' are).
        distance_grids: also store per-part signed distance grids (sub-voxel targets).
        winding_engine: winding-number implementation (:mod:`~.winding_igl`): not part
            of the config, since the engines agree (``benchmarks/winding.py``).
    Returns:
        The manifest (also written to ``out_dir/manifest.json``).
    Raises:
        ShapeDataError: ``out_dir`` holds a manifest with a different config, or one key
            appears with two different splits. Items whose files are bad are recorded
            under ``failed`` and skipped.
        MissingDependencyError: ``winding_engine="igl"`` without libigl installed.
    """
    from tqdm import tqdm

    winding_engine = resolve_engine(winding_engine)  # fail before any work
    out = Path(out_dir)
    (out / "records").mkdir(parents=True, exist_ok=True)
    config = {
        "voxel_resolution": int(voxel_resolution),
        "occupancy_resolution": int(occupancy_resolution),
        "n_surface": int(n_surface),
        "seed": int(seed),
        "method": str(method),
    }
    if distance_grids:  # only when asked, so caches prepared without them keep their config
        config["distance_grids"] = True
    manifest = _read_manifest(out) if (out / MANIFEST).is_file() else None
    if manifest is None:
        manifest = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "config": config, "shapes": [], "failed": []}
    elif manifest.get("config") != config:
        raise ShapeDataError(
            f"{out / MANIFEST}: prepared with config {manifest.get('config')}, asked for "
            f"{config}; use another --out folder or delete this one"
        )
    items = list(sources)
    _check_splits(items, manifest)
    done = {e["key"] for e in manifest["shapes"] if (out / e["file"]).is_file()}
    manifest["shapes"] = [e for e in manifest["shapes"] if e["key"] in done]
    todo = [item for item in items if item.key not in done]
    build = functools.partial(
        _prepare_one,
        out=out,
        seed=seed,
        voxel_resolution=voxel_resolution,
        occupancy_resolution=occupancy_resolution,
        n_surface=n_surface,
        method=method,
        distance_grids=distance_grids,
        winding_engine=winding_engine,
    )
    with contextlib.ExitStack() as stack:
        if workers > 1 and len(todo) > 1:
            pool = stack.enter_context(ProcessPoolExecutor(max_workers=workers))
            results = pool.map(build, todo)  # in input order, so the manifest is too
        else:
            results = map(build, todo)
        bar = tqdm(results, total=len(todo), desc="preparing shapes", unit="shape", disable=not progress)
        for result in bar:
            bar.set_postfix_str(result["key"], refresh=False)
            manifest["failed"] = [f for f in manifest["failed"] if f["key"] != result["key"]]
            if "error" in result:
                manifest["failed"].append(result)
                tqdm.write(f"skipped {result['key']}: {result['error']}")
            else:
                manifest["shapes"].append(result)
            _write_manifest(out, manifest)
    _write_manifest(out, manifest)
    return manifest


def _prepare_one(
    item: ShapeItem,
    out: Path,
    seed: int,
    voxel_resolution: int,
    occupancy_resolution: int,
    n_surface: int,
    method: str,
    distance_grids: bool = False,
    winding_engine: str = "auto",
) -> dict[str, Any]:
    """Build and save one record; returns its manifest entry, or ``{"key", "error"}``."""
    start = time.perf_counter()
    rng = np.random.default_rng([seed, zlib.crc32(item.key.encode())])
    try:
        mesh = item.load()
        record = build_record(
            mesh,
            voxel_resolution,
            occupancy_resolution,
            n_surface,
            rng,
            method=method,
            distance_grids=distance_grids,
            winding_engine=winding_engine,
        )
    except ShapeDataError as exc:
        return {"key": item.key, "error": str(exc)}
    file = f"records/{item.key}.npz"
    (out / file).parent.mkdir(parents=True, exist_ok=True)
    save_record(record, out / file)
    return {
        "key": item.key,
        "file": file,
        "category": item.category,
        "split": item.split,
        "source": item.source,
        "n_parts": record.n_parts,
        "seconds": round(time.perf_counter() - start, 3),
    }


def read_manifest(out_dir: str | Path) -> dict[str, Any]:
    """The manifest of a prepared dataset folder."""
    return _read_manifest(Path(out_dir))


def _read_manifest(out: Path) -> dict[str, Any]:
    path = out / MANIFEST
    if not path.is_file():
        raise ShapeDataError(f"{path}: file not found (run `splice data prepare` first)")
    manifest = read_json(path)
    if manifest.get("format") != FORMAT_NAME or manifest.get("version") != FORMAT_VERSION:
        raise ShapeDataError(
            f"{path}: not a version-{FORMAT_VERSION} {FORMAT_NAME} manifest "
            f"(format {manifest.get('format')!r}, version {manifest.get('version')!r})"
        )
    return manifest


def _write_manifest(out: Path, manifest: dict[str, Any]) -> None:
    tmp = out / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=1), encoding="utf-8")
    os.replace(tmp, out / MANIFEST)


def _check_splits(items: list[ShapeItem], manifest: dict[str, Any]) -> None:
    split_of = {e["key"]: e["split"] for e in manifest["shapes"]}
    for item in items:
        previous = split_of.setdefault(item.key, item.split)
        if previous != item.split:
            raise ShapeDataError(
                f"shape {item.key} appears in split {previous!r} and {item.split!r}; train and test must stay disjoint"
            )
