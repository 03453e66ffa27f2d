"""Dataset preparation (manifest, resume, splits), RecordDataset and the CLI."""

from __future__ import annotations

import argparse
import json
import sys
import types

import numpy as np
import pytest
from splice_data_testlib import boxes_mesh, write_npz

from splice_neural.data import prepare as prepare_module
from splice_neural.data.errors import ShapeDataError
from splice_neural.data.prepare import prepare_dataset, read_manifest
from splice_neural.data.record import TrainingRecord
from splice_neural.data.sources import ShapeItem, procedural_items, real_items

SMALL = {"voxel_resolution": 8, "occupancy_resolution": 16, "n_surface": 256}


def _stand_in_generator() -> types.ModuleType:
    """What splice_neural.data.procedural will expose: generate(category, seed), CATEGORIES."""
    module = types.ModuleType("stand_in_procedural")
    module.CATEGORIES = ("chair", "table")

    def generate(category: str, seed: int):
        rng = np.random.default_rng(seed)
        h = 0.3 + 0.2 * rng.random()
        return boxes_mesh(
            [((0, h, 0), (1, h + 0.1, 1)), ((0, 0, 0), (0.1, h, 0.1))],
            labels=["top", "leg"],
            category=category,
            source=f"procedural:{category}:{seed}",
        )

    module.generate = generate
    return module


@pytest.fixture
def real_root(tmp_path):
    """A two-shape folder in the real set's layout (a train and a test PSB table)."""
    root = tmp_path / "real"
    rows = ["category,split,file,source,orig_id,n_parts"]
    for split, psb_id in (("train", 141), ("test", 145)):
        folder = root / "table" / split
        folder.mkdir(parents=True)
        mesh = boxes_mesh([((0, 0, 0), (2, 1, 0.1)), ((0, 0, 0.1), (0.2, 0.2, 1.0))], category="table")
        write_npz(
            folder / f"psb_{psb_id}.npz", mesh, meta_dict={"source": "psb", "category": "table", "orig_id": str(psb_id)}
        )
        rows.append(f"table,{split},table/{split}/psb_{psb_id}.npz,psb,{psb_id},2")
    (root / "index.csv").write_text("\n".join(rows) + "\n")
    return root


def test_real_items_follow_index_split(real_root):
    items = real_items(real_root)
    assert [(i.key, i.split, i.source) for i in items] == [
        ("real/table/psb_141", "train", "psb"),
        ("real/table/psb_145", "test", "psb"),
    ]
    mesh = items[0].load()  # canonical: psb 141 is z-up in the file ("x -z y")
    lo, hi = mesh.bounds()
    assert np.isclose((hi - lo).max(), 1.0) and np.argmin(hi - lo) == 1  # thin slab: y


def test_real_items_bad_index(tmp_path):
    with pytest.raises(ShapeDataError, match="index.csv: file not found"):
        real_items(tmp_path)
    (tmp_path / "index.csv").write_text("category,split,file,source\nchair,val,a.npz,psb\n")
    with pytest.raises(ShapeDataError, match="unknown split 'val'"):
        real_items(tmp_path)


def test_procedural_items_with_stand_in():
    gen = _stand_in_generator()
    items = procedural_items(2, generator=gen, seed=10)
    assert [i.key for i in items] == [
        "procedural/chair/000010",
        "procedural/chair/000011",
        "procedural/table/000010",
        "procedural/table/000011",
    ]
    assert all(i.split == "train" and i.source == "procedural" for i in items)
    mesh = items[0].load()
    assert np.isclose(np.ptp(mesh.vertices, axis=0).max(), 1.0)  # canonicalised
    with pytest.raises(ShapeDataError, match="no categories"):
        procedural_items(1, categories=["sofa"], generator=gen)


def test_prepare_manifest_resume_and_dataset(tmp_path, real_root, monkeypatch):
    items = real_items(real_root) + procedural_items(1, generator=_stand_in_generator())
    out = tmp_path / "ds"
    manifest = prepare_dataset(items, out, progress=False, **SMALL)
    assert len(manifest["shapes"]) == 4 and manifest["failed"] == []
    entry = manifest["shapes"][0]
    assert set(entry) >= {"file", "category", "split", "source", "n_parts", "seconds"}
    assert (out / entry["file"]).is_file()
    assert read_manifest(out) == json.loads((out / "manifest.json").read_text())

    # resumable: nothing is rebuilt on a second run
    def boom(*args, **kwargs):
        raise AssertionError("rebuilt a finished shape")

    monkeypatch.setattr(prepare_module, "build_record", boom)
    again = prepare_dataset(items, out, progress=False, **SMALL)
    assert [e["key"] for e in again["shapes"]] == [e["key"] for e in manifest["shapes"]]
    monkeypatch.undo()

    # a deleted record is rebuilt, with the same (order-independent) seed
    first = np.load(out / entry["file"])["surface_points"]
    (out / entry["file"]).unlink()
    prepare_dataset(items[::-1], out, progress=False, **SMALL)
    np.testing.assert_array_equal(np.load(out / entry["file"])["surface_points"], first)

    with pytest.raises(ShapeDataError, match="config"):
        prepare_dataset(items, out, progress=False, voxel_resolution=16)
    leak = ShapeItem(items[1].key, "table", "train", "psb", items[1].load)
    with pytest.raises(ShapeDataError, match="disjoint"):
        prepare_dataset([leak], out, progress=False, **SMALL)

    from torch.utils.data import DataLoader, Dataset

    from splice_neural.data.record_dataset import RecordDataset

    train, test = RecordDataset(out, split="train"), RecordDataset(out, split="test")
    assert isinstance(train, Dataset)
    assert len(train) == 3 and len(test) == 1
    assert {e["key"] for e in test.entries} == {"real/table/psb_145"}
    assert not {e["key"] for e in train.entries} & {e["key"] for e in test.entries}
    assert len(RecordDataset(out, sources=["procedural"])) == 2
    batch = next(iter(DataLoader(train, batch_size=2, collate_fn=list)))
    assert len(batch) == 2 and all(isinstance(r, TrainingRecord) for r in batch)
    assert batch[0].voxel_resolution == 8 and batch[0].occupancy_resolution == 16


def test_prepare_records_bad_shapes_as_failed(tmp_path):
    def bad():
        raise ShapeDataError("broken.obj: face index out of range")

    item = ShapeItem("real/chair/broken", "chair", "train", "psb", bad)
    manifest = prepare_dataset([item], tmp_path / "ds", progress=False, **SMALL)
    assert manifest["shapes"] == []
    assert manifest["failed"] == [{"key": "real/chair/broken", "error": "broken.obj: face index out of range"}]


def _small_prepare(out, *sources: str) -> list[str]:
    """``splice data prepare`` arguments for ``sources`` into ``out``, at test-sized grids."""
    grids = ["--voxel-res", "8", "--occ-res", "16", "--n-surface", "256", "--quiet"]
    return ["data", "prepare", *sources, "--out", str(out), *grids]


def test_cli_prepare(tmp_path, real_root, monkeypatch, capsys):
    from splice_apps.cli.cmd_data import register

    monkeypatch.setitem(sys.modules, "splice_neural.data.procedural", _stand_in_generator())
    parser = argparse.ArgumentParser(prog="splice")
    register(parser.add_subparsers(dest="command"))
    out = tmp_path / "cli"
    args = parser.parse_args(_small_prepare(out, "--real", str(real_root), "--procedural", "1"))
    assert args.func(args) == 0
    assert "4 shapes" in capsys.readouterr().out
    assert read_manifest(out)["config"]["occupancy_resolution"] == 16
    args = parser.parse_args(["data", "prepare", "--out", str(out)])
    assert args.func(args) == 2
    with pytest.raises(SystemExit):
        parser.parse_args(["data"])  # a subcommand is required


def test_parallel_workers_give_the_same_records(real_root, tmp_path):
    serial = prepare_dataset(real_items(real_root), tmp_path / "serial", progress=False, **SMALL)
    parallel = prepare_dataset(real_items(real_root), tmp_path / "parallel", progress=False, workers=2, **SMALL)
    strip = [{k: v for k, v in e.items() if k != "seconds"} for e in serial["shapes"]]
    assert strip == [{k: v for k, v in e.items() if k != "seconds"} for e in parallel["shapes"]]
    for entry in serial["shapes"]:
        a = np.load(tmp_path / "serial" / entry["file"])
        b = np.load(tmp_path / "parallel" / entry["file"])
        assert sorted(a.files) == sorted(b.files)
        assert all(np.array_equal(a[k], b[k]) for k in a.files)


def test_procedural_shapes_prepare_in_worker_processes(tmp_path):
    """The real generator's items must pickle (a module cannot): --workers 2 on procedural shapes."""
    items = procedural_items(1, categories=["chair", "table"], seed=3)
    items += procedural_items(1, categories=["chair"], seed=100_000, split="test")
    parallel = prepare_dataset(items, tmp_path / "parallel", progress=False, workers=2, **SMALL)
    serial = prepare_dataset(items, tmp_path / "serial", progress=False, **SMALL)
    assert parallel["failed"] == [] and len(parallel["shapes"]) == 3
    assert [e["split"] for e in parallel["shapes"]] == ["train", "train", "test"]
    for entry in serial["shapes"]:
        a = np.load(tmp_path / "serial" / entry["file"])
        b = np.load(tmp_path / "parallel" / entry["file"])
        assert all(np.array_equal(a[k], b[k]) for k in a.files)


def test_cli_procedural_test_split_and_encode(tmp_path, capsys):
    from splice_apps.cli.cmd_data import PROCEDURAL_TEST_SEED, register
    from splice_neural.diffusion.shape_set import load_shape_set
    from splice_neural.model.checkpoint import save_checkpoint
    from splice_neural.train.config import TrainConfig
    from tests.tiny_models import tiny_model

    parser = argparse.ArgumentParser(prog="splice")
    register(parser.add_subparsers(dest="command"))
    out = tmp_path / "ds"
    args = parser.parse_args(_small_prepare(out, "--procedural", "1", "--procedural-test", "1"))
    assert args.func(args) == 0
    shapes = read_manifest(out)["shapes"]
    test_keys = {e["key"] for e in shapes if e["split"] == "test"}
    assert len(test_keys) == 4 and all(k.endswith(f"{PROCEDURAL_TEST_SEED:06d}") for k in test_keys)

    model = tiny_model(seed=0)
    checkpoint = tmp_path / "ckpt"
    save_checkpoint(model, TrainConfig(model=model.config), checkpoint)
    encoded = tmp_path / "set.npz"
    args = parser.parse_args(
        ["data", "encode", str(out), "--checkpoint", str(checkpoint), "--out", str(encoded), "--quiet"]
    )
    assert args.func(args) == 0
    assert "4 shapes" in capsys.readouterr().out
    shapes_out = load_shape_set(encoded)
    assert len(shapes_out) == 4 and all(s.dim_z == model.config.latent_dim for s in shapes_out)
    args = parser.parse_args(
        [
            "data",
            "encode",
            str(out),
            "--sources",
            "psb",
            "--checkpoint",
            str(checkpoint),
            "--out",
            str(tmp_path / "none.npz"),
            "--quiet",
        ]
    )
    assert args.func(args) == 1 and "no train shapes" in capsys.readouterr().out
