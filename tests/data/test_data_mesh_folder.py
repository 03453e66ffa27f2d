"""``data prepare --meshes DIR``: a folder of the user's own OBJ/GLB files -> the trainer's cache."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
import trimesh

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.mesh_folder import (
    MESH_FOLDER_SOURCE,
    find_mesh_files,
    mesh_folder_items,
    read_test_list,
    split_by_fraction,
    split_by_list,
)
from splice_neural.data.prepare import read_manifest
from splice_neural.data.record_dataset import RecordDataset

#: (name, size, centre) of a box chair's parts; ``leg`` shares a name as exporters write it.
CHAIR = [
    ("Seat", (0.8, 0.1, 0.8), (0.0, 0.5, 0.0)),
    ("Back.001", (0.8, 0.8, 0.1), (0.0, 0.95, -0.35)),
    ("leg_1", (0.1, 0.5, 0.1), (0.35, 0.2, 0.35)),
    ("leg_2", (0.1, 0.5, 0.1), (-0.35, 0.2, 0.35)),
    ("leg_3", (0.1, 0.5, 0.1), (0.35, 0.2, -0.35)),
    ("leg_4", (0.1, 0.5, 0.1), (-0.35, 0.2, -0.35)),
]


def write_chair(path, height: float = 1.0) -> None:
    """A box chair with named parts, as OBJ (one ``o`` per part) or GLB (one node per part)."""
    scene = trimesh.Scene()
    for name, size, centre in CHAIR:
        box = trimesh.creation.box(size)
        box.apply_translation(np.multiply(centre, (1.0, height, 1.0)))
        scene.add_geometry(box, node_name=name, geom_name=name)
    if path.suffix == ".glb":
        scene.export(path)
        return
    lines, count = [], 0
    for name, geometry in scene.geometry.items():
        lines.append(f"o {name}")
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in geometry.vertices]
        lines += [f"f {a + 1 + count} {b + 1 + count} {c + 1 + count}" for a, b, c in geometry.faces]
        count += len(geometry.vertices)
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def chairs(tmp_path):
    """Three box chairs at the top of a folder (two OBJ, one GLB), plus a stray text file."""
    root = tmp_path / "mine"
    root.mkdir()
    for k, name in enumerate(["a.obj", "b.obj", "c.glb"]):
        write_chair(root / name, height=1.0 + 0.2 * k)
    (root / "notes.txt").write_text("not a mesh\n")
    return root


def prepare_parser() -> argparse.ArgumentParser:
    from splice_apps.cli.cmd_data import register

    parser = argparse.ArgumentParser(prog="splice")
    register(parser.add_subparsers(dest="command"))
    return parser


SMALL = ["--voxel-res", "8", "--occ-res", "16", "--n-surface", "256", "--quiet"]


def test_prepare_meshes_builds_the_trainers_cache(chairs, tmp_path, capsys):
    out = tmp_path / "cache"
    args = prepare_parser().parse_args(
        ["data", "prepare", "--meshes", str(chairs), "--category", "chair", "--out", str(out), *SMALL]
    )
    assert args.func(args) == 0
    assert "3 shapes" in capsys.readouterr().out
    manifest = read_manifest(out)
    assert manifest["failed"] == []
    entries = {e["key"]: e for e in manifest["shapes"]}
    assert set(entries) == {f"{MESH_FOLDER_SOURCE}/chair/{stem}" for stem in "abc"}
    assert [e["split"] for e in entries.values()].count("test") == 1  # round(0.2 * 3) = 1
    assert {e["source"] for e in entries.values()} == {MESH_FOLDER_SOURCE}
    records = RecordDataset(out, split="train")
    assert len(records) == 2
    for k in range(len(records)):
        record = records[k]
        assert record.category == "chair" and record.n_parts == 6
        assert sorted(record.part_labels) == ["back", "leg", "leg", "leg", "leg", "seat"]  # normalised names
        assert record.part_voxels.shape[1:] == (8, 8, 8) and record.occupancy_grids.shape[1:] == (16, 16, 16)
        assert np.abs(record.surface_points).max() <= 0.5 + 1e-5  # the canonical frame
        assert record.occupancy_grids.any(axis=(1, 2, 3)).all()


def test_categories_come_from_subfolders_unless_given(tmp_path):
    root = tmp_path / "mine"
    for folder, stem in (("chair", "a"), ("chair", "b"), ("stool", "a")):
        (root / folder).mkdir(parents=True, exist_ok=True)
        write_chair(root / folder / f"{stem}.obj")
    files = find_mesh_files(root)
    assert [(f.category, f.relative, f.key) for f in files] == [
        ("chair", "chair/a", "meshes/chair/a"),
        ("chair", "chair/b", "meshes/chair/b"),
        ("stool", "stool/a", "meshes/stool/a"),
    ]
    assert {f.category for f in find_mesh_files(root, category="seat")} == {"seat"}
    write_chair(root / "loose.obj")
    with pytest.raises(ShapeDataError, match="--category"):
        find_mesh_files(root)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ShapeDataError, match="no .glb/.gltf/.obj files"):
        find_mesh_files(tmp_path / "empty", category="x")
    with pytest.raises(ShapeDataError, match="not a folder"):
        find_mesh_files(root / "loose.obj")


def test_two_files_with_one_key_are_refused(tmp_path):
    root = tmp_path / "mine"
    root.mkdir()
    write_chair(root / "a.obj")
    write_chair(root / "a.glb")
    with pytest.raises(ShapeDataError, match="rename one"):
        find_mesh_files(root, category="chair")


def test_split_by_fraction_is_seeded_per_category_and_order_free(tmp_path):
    root = tmp_path / "mine"
    for folder, n in (("chair", 10), ("table", 2), ("lamp", 1)):
        (root / folder).mkdir(parents=True)
        for k in range(n):
            (root / folder / f"s{k}.obj").write_text("")  # only names matter for the split
    files = find_mesh_files(root)
    splits = split_by_fraction(files, 0.2, seed=0)
    test = {rel for rel, split in splits.items() if split == "test"}
    assert sum(r.startswith("chair/") for r in test) == 2  # round(0.2 * 10)
    assert sum(r.startswith("table/") for r in test) == 1  # at least one of two
    assert "lamp/s0" not in test  # a lone shape trains
    assert split_by_fraction(list(reversed(files)), 0.2, seed=0) == splits
    assert split_by_fraction(files, 0.2, seed=1) != splits
    assert set(split_by_fraction(files, 0.0).values()) == {"train"}
    with pytest.raises(ShapeDataError, match=r"\[0, 1\)"):
        split_by_fraction(files, 1.0)


def test_split_by_list_names_stems_or_relative_paths(tmp_path):
    root = tmp_path / "mine"
    for folder in ("chair", "table"):
        (root / folder).mkdir(parents=True)
        for stem in ("a", "b"):
            (root / folder / f"{stem}.obj").write_text("")
    listing = tmp_path / "test.txt"
    listing.write_text("# held out\na.obj\n\ntable/b   # by path\n")
    entries = read_test_list(listing)
    assert entries == ["a", "table/b"]
    splits = split_by_list(find_mesh_files(root), entries)
    assert splits == {"chair/a": "test", "chair/b": "train", "table/a": "test", "table/b": "test"}
    with pytest.raises(ShapeDataError, match="not in the folder: c"):
        split_by_list(find_mesh_files(root), ["c"])


def test_prepare_meshes_with_a_test_list(chairs, tmp_path):
    listing = tmp_path / "test.txt"
    listing.write_text("b\nc\n")
    out = tmp_path / "cache"
    args = prepare_parser().parse_args(
        [
            "data",
            "prepare",
            "--meshes",
            str(chairs),
            "--category",
            "chair",
            "--test-list",
            str(listing),
            "--out",
            str(out),
            *SMALL,
        ]
    )
    assert args.func(args) == 0
    splits = {e["key"].rsplit("/", 1)[-1]: e["split"] for e in read_manifest(out)["shapes"]}
    assert splits == {"a": "train", "b": "test", "c": "test"}


def test_mesh_items_load_like_splice_import(chairs):
    items = mesh_folder_items(chairs, category="chair", test_fraction=0.0, split_components=True)
    mesh = items[0].load()
    assert mesh.category == "chair" and mesh.n_parts == 6
    lo, hi = mesh.bounds()
    assert np.isclose(np.max(hi - lo), 1.0) and np.allclose((lo + hi) / 2, 0.0, atol=1e-9)


def test_meshes_options_without_meshes_are_refused(tmp_path, capsys):
    args = prepare_parser().parse_args(["data", "prepare", "--category", "chair", "--out", str(tmp_path / "x")])
    assert args.func(args) == 2
    assert "go with --meshes" in capsys.readouterr().out
