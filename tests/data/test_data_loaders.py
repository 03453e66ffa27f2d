"""Loaders: real-set npz, PartNet folders, trimesh scenes/OBJ groups, boxes, dispatch."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from splice_data_testlib import REAL_DATA, box, boxes_mesh, write_npz

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.load_any import load_segmented
from splice_neural.data.load_boxes import load_boxes_json, load_mesh_with_boxes, segment_by_boxes
from splice_neural.data.load_npz import load_npz
from splice_neural.data.load_partnet import load_partnet_dir
from splice_neural.data.load_trimesh import load_trimesh_parts
from splice_neural.data.obj_io import read_obj
from splice_neural.data.segmented_mesh import SegmentedMesh


def _obj_text(v: np.ndarray, f: np.ndarray) -> str:
    return "".join(f"v {x} {y} {z}\n" for x, y, z in v) + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f)


# --------------------------------------------------------------------------- SegmentedMesh
def test_segmented_mesh_validation_names_source():
    v, f = box((0, 0, 0), (1, 1, 1))
    with pytest.raises(ShapeDataError, match="src.obj: .*non-finite"):
        SegmentedMesh(np.where(np.arange(24).reshape(8, 3) == 4, np.nan, v), f, np.zeros(12), ["a"], source="src.obj")
    with pytest.raises(ShapeDataError, match="out of range"):
        SegmentedMesh(v, f + 1, np.zeros(12), ["a"], source="x")
    with pytest.raises(ShapeDataError, match="empty part"):
        SegmentedMesh(v, f, np.zeros(12), ["a", "b"], source="x")
    with pytest.raises(ShapeDataError, match="no parts"):
        SegmentedMesh(v, f, np.zeros(12), [], source="x")
    assert issubclass(ShapeDataError, ValueError)


# --------------------------------------------------------------------------- npz
def test_npz_real_files_partnet_and_psb():
    pn = load_npz(f"{REAL_DATA}/chair/train/partnet_173.npz")
    assert pn.category == "chair" and pn.n_parts == 6
    assert pn.part_labels[2] == "leg" and pn.part_labels[0] == "back_single_surface"
    psb = load_npz(f"{REAL_DATA}/chair/train/psb_101.npz")
    assert psb.part_labels[0] == "segment_0" and psb.faces.dtype == np.int64


def test_npz_synthetic_roundtrip_and_category_from_folder(tmp_path, table_mesh):
    folder = tmp_path / "table" / "train"
    folder.mkdir(parents=True)
    write_npz(folder / "a.npz", table_mesh, meta_dict={"source": "psb", "orig_id": "141"})
    mesh = load_npz(folder / "a.npz")
    assert mesh.category == "table"  # no category in meta: from the folder
    assert mesh.part_labels == ("top", "leg", "leg")
    np.testing.assert_allclose(mesh.vertices, table_mesh.vertices, atol=1e-6)


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"vertices": np.full((24, 3), np.nan, np.float32)}, "non-finite"),
        ({"faces": np.full((36, 3), 99, np.int32)}, "out of range"),
        ({"part_names": np.array([], dtype=str)}, "no parts"),
        ({"part_names": np.array(["a", "b", "c", "d"])}, "empty part"),
        ({"meta": np.array("{not json")}, "unreadable meta JSON"),
        ({"face_part": None}, "missing keys"),
    ],
)
def test_npz_bad_files(tmp_path, table_mesh, overrides, message):
    path = tmp_path / "bad.npz"
    write_npz(path, table_mesh, **overrides)
    with pytest.raises(ShapeDataError, match=message) as info:
        load_npz(path)
    assert str(path) in str(info.value)


def test_npz_missing_and_not_npz(tmp_path):
    with pytest.raises(ShapeDataError, match="file not found"):
        load_npz(tmp_path / "nope.npz")
    (tmp_path / "junk.npz").write_text("hello")
    with pytest.raises(ShapeDataError, match="junk.npz: not a readable"):
        load_npz(tmp_path / "junk.npz")


# --------------------------------------------------------------------------- PartNet folders
def _partnet_fixture(root: Path, *, leaf_objs=(["new-0"], ["new-1", "new-2"]), hierarchy: str | None = None) -> Path:
    (root / "objs").mkdir(parents=True)
    for k in range(3):
        v, f = box((k, 0, 0), (k + 0.5, 1, 1))
        (root / "objs" / f"new-{k}.obj").write_text(_obj_text(v, f))
    tree = [
        {
            "id": 0,
            "name": "chair",
            "objs": ["new-0", "new-1", "new-2"],
            "children": [
                {
                    "id": 1,
                    "name": "chair_back",
                    "objs": ["new-0"],
                    "children": [{"id": 2, "name": "back_surface", "objs": list(leaf_objs[0])}],
                },
                {
                    "id": 3,
                    "name": "chair_base",
                    "objs": ["new-1", "new-2"],
                    "children": [{"id": 4, "name": "leg", "objs": list(leaf_objs[1])}],
                },
            ],
        }
    ]
    (root / "result_after_merging.json").write_text(hierarchy or json.dumps(tree))
    (root / "meta.json").write_text(json.dumps({"model_cat": "Chair", "anno_id": "7"}))
    return root


def test_partnet_dir_leaves_are_parts(tmp_path):
    root = _partnet_fixture(tmp_path / "7")
    mesh = load_partnet_dir(root)
    assert mesh.part_labels == ("back_surface", "leg")
    assert mesh.category == "chair"
    assert np.bincount(mesh.face_part).tolist() == [12, 24]
    # the leaf's union of objs: part 1 spans new-1 and new-2 (x in [1, 2.5])
    v1 = mesh.vertices[np.unique(mesh.part_faces(1))]
    assert v1[:, 0].min() == 1.0 and v1[:, 0].max() == 2.5
    assert load_segmented(root).n_parts == 2
    assert load_segmented(root / "result_after_merging.json").n_parts == 2


def test_partnet_bad_cases(tmp_path):
    with pytest.raises(ShapeDataError, match="not found"):
        load_partnet_dir(tmp_path / "missing")
    bad_json = _partnet_fixture(tmp_path / "a", hierarchy="[{oops")
    with pytest.raises(ShapeDataError, match="result_after_merging.json: unreadable JSON"):
        load_partnet_dir(bad_json)
    no_objs = _partnet_fixture(tmp_path / "b", leaf_objs=([], ["new-1"]))
    with pytest.raises(ShapeDataError, match="lists no objs .empty part"):
        load_partnet_dir(no_objs)
    missing_obj = _partnet_fixture(tmp_path / "c", leaf_objs=(["new-9"], ["new-1"]))
    with pytest.raises(ShapeDataError, match="new-9.obj: file not found"):
        load_partnet_dir(missing_obj)
    empty = _partnet_fixture(tmp_path / "d", hierarchy="[]")
    with pytest.raises(ShapeDataError, match="no parts"):
        load_partnet_dir(empty)
    nan_obj = _partnet_fixture(tmp_path / "e")
    (nan_obj / "objs" / "new-0.obj").write_text("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(ShapeDataError, match="new-0.obj: non-finite"):
        load_partnet_dir(nan_obj)
    bad_index = _partnet_fixture(tmp_path / "f")
    (bad_index / "objs" / "new-0.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    with pytest.raises(ShapeDataError, match="new-0.obj: face index 7 out of range"):
        load_partnet_dir(bad_index)
    no_faces = _partnet_fixture(tmp_path / "g")
    (no_faces / "objs" / "new-0.obj").write_text("v 0 0 0\n")
    with pytest.raises(ShapeDataError, match="has no faces"):
        load_partnet_dir(no_faces)


def test_read_obj_polygons_and_relative_indices(tmp_path):
    path = tmp_path / "q.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 -1/1\n")
    v, f = read_obj(path)
    assert v.shape == (4, 3) and f.tolist() == [[0, 1, 2], [0, 2, 3]]


# --------------------------------------------------------------------------- trimesh
def test_glb_scene_nodes_are_parts(tmp_path):
    import trimesh

    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box((1, 0.1, 1)), node_name="seat", geom_name="slab")
    leg = trimesh.creation.box((0.1, 1, 0.1))
    scene.add_geometry(
        leg, node_name="leg_a", geom_name="leg", transform=trimesh.transformations.translation_matrix([0.4, -0.5, 0.4])
    )
    scene.add_geometry(
        leg, node_name="leg_b", geom_name="leg", transform=trimesh.transformations.translation_matrix([-0.4, -0.5, 0.4])
    )
    path = tmp_path / "s.glb"
    scene.export(path)
    mesh = load_segmented(path)
    assert sorted(mesh.part_labels) == ["leg_a", "leg_b", "seat"]
    leg_a = mesh.vertices[np.unique(mesh.part_faces(mesh.part_labels.index("leg_a")))]
    np.testing.assert_allclose(leg_a.mean(0), [0.4, -0.5, 0.4], atol=1e-6)  # node transform


def test_obj_groups_are_parts(tmp_path):
    v0, f0 = box((0, 0, 0), (1, 1, 1))
    v1, f1 = box((2, 0, 0), (3, 1, 1))
    text = "".join(f"v {x} {y} {z}\n" for x, y, z in np.concatenate([v0, v1]))
    text += "o seat\n" + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f0)
    text += "o leg\n" + "".join(f"f {a + 9} {b + 9} {c + 9}\n" for a, b, c in f1)
    path = tmp_path / "g.obj"
    path.write_text(text)
    mesh = load_trimesh_parts(path)
    assert sorted(mesh.part_labels) == ["leg", "seat"]
    seat = mesh.vertices[np.unique(mesh.part_faces(mesh.part_labels.index("seat")))]
    assert seat[:, 0].max() == 1.0


def test_trimesh_bad_files(tmp_path):
    with pytest.raises(ShapeDataError, match="file not found"):
        load_trimesh_parts(tmp_path / "none.glb")
    (tmp_path / "junk.glb").write_text("garbage")
    with pytest.raises(ShapeDataError, match="junk.glb: unreadable"):
        load_trimesh_parts(tmp_path / "junk.glb")
    (tmp_path / "broken.gltf").write_text('{"asset": {"version": "2.0"}, "nodes": [')
    with pytest.raises(ShapeDataError, match="broken.gltf: unreadable"):
        load_segmented(tmp_path / "broken.gltf")
    (tmp_path / "points.obj").write_text("v 0 0 0\nv 1 0 0\n")
    with pytest.raises(ShapeDataError, match="no parts"):
        load_trimesh_parts(tmp_path / "points.obj")
    (tmp_path / "nan.obj").write_text("v 0 0 nan\nv 1 0 0\nv 0 1 0\no a\nf 1 2 3\n")
    with pytest.raises(ShapeDataError, match="non-finite"):
        load_trimesh_parts(tmp_path / "nan.obj")
    (tmp_path / "idx.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\no a\nf 1 2 9\n")
    with pytest.raises(ShapeDataError, match="idx.obj: face index 9 out of range"):
        load_trimesh_parts(tmp_path / "idx.obj")


# --------------------------------------------------------------------------- boxes
def test_boxes_centroid_then_nearest(table_mesh):
    boxes = [
        {"min": [-0.6, 0.1, -0.4], "max": [0.6, 0.25, 0.4], "label": "top"},
        {"min": [-0.5, -0.4, -0.1], "max": [-0.3, 0.1, 0.1], "label": "leg"},
        ([0.3, -0.4, -0.1], [0.5, 0.1, 0.1]),  # pair form, default label
    ]
    mesh = segment_by_boxes(table_mesh.vertices, table_mesh.faces, boxes)
    # leg caps at y=0.1 touch the top box too: the smaller (leg) box wins; leg bottoms at
    # y=-0.5 lie outside every box and go to the nearest one: still legs
    np.testing.assert_array_equal(mesh.face_part, table_mesh.face_part)
    assert mesh.part_labels == ("top", "leg", "part_2")


def test_boxes_smallest_containing_box_wins(table_mesh):
    big = {"min": [-1, -1, -1], "max": [1, 1, 1], "label": "all"}
    small = {"min": [0.3, -0.6, -0.1], "max": [0.5, 0.05, 0.1], "label": "leg"}
    mesh = segment_by_boxes(table_mesh.vertices, table_mesh.faces, [big, small])
    legs = table_mesh.face_part == 2
    centroids = table_mesh.vertices[table_mesh.faces].mean(1)
    inside_small = legs & (centroids[:, 1] < 0.05)
    assert np.all(mesh.face_part[inside_small] == 1)
    assert np.all(mesh.face_part[~legs] == 0)


def test_boxes_json_and_bad_cases(tmp_path, table_mesh):
    mesh_path = tmp_path / "t.obj"
    mesh_path.write_text(_obj_text(table_mesh.vertices, table_mesh.faces))
    spec = {
        "mesh": "t.obj",
        "category": "table",
        "parts": [
            {"min": [-0.6, 0.05, -0.4], "max": [0.6, 0.25, 0.4], "label": "top"},
            {"min": [-0.6, -0.6, -0.4], "max": [0.6, 0.05, 0.4], "label": "legs"},
        ],
    }
    path = tmp_path / "t.boxes.json"
    path.write_text(json.dumps(spec))
    mesh = load_segmented(path)
    assert mesh.category == "table" and mesh.part_labels == ("top", "legs")
    assert load_mesh_with_boxes(mesh_path, spec["parts"]).n_parts == 2

    with pytest.raises(ShapeDataError, match="no parts"):
        segment_by_boxes(table_mesh.vertices, table_mesh.faces, [], source="s")
    far_box = {"min": [5, 5, 5], "max": [6, 6, 6]}
    with pytest.raises(ShapeDataError, match="empty part"):
        segment_by_boxes(table_mesh.vertices, table_mesh.faces, [spec["parts"][0], far_box])
    with pytest.raises(ShapeDataError, match="min > max"):
        segment_by_boxes(table_mesh.vertices, table_mesh.faces, [{"min": [1] * 3, "max": [0] * 3}])
    with pytest.raises(ShapeDataError, match="box 0 is malformed"):
        segment_by_boxes(table_mesh.vertices, table_mesh.faces, [{"lo": [0] * 3}])
    with pytest.raises(ShapeDataError, match="non-finite"):
        segment_by_boxes(table_mesh.vertices * np.nan, table_mesh.faces, spec["parts"])
    with pytest.raises(ShapeDataError, match="out of range"):
        segment_by_boxes(table_mesh.vertices, table_mesh.faces + 100, spec["parts"])
    (tmp_path / "bad.boxes.json").write_text("{nope")
    with pytest.raises(ShapeDataError, match="bad.boxes.json: unreadable JSON"):
        load_boxes_json(tmp_path / "bad.boxes.json")
    (tmp_path / "nomesh.boxes.json").write_text(json.dumps({"mesh": "zz.obj", "parts": []}))
    with pytest.raises(ShapeDataError, match="zz.obj: file not found"):
        load_boxes_json(tmp_path / "nomesh.boxes.json")


# --------------------------------------------------------------------------- dispatch
def test_dispatch_errors(tmp_path):
    with pytest.raises(ShapeDataError, match="file not found"):
        load_segmented(tmp_path / "x.npz")
    (tmp_path / "x.stl").write_text("solid")
    with pytest.raises(ShapeDataError, match="unsupported file type"):
        load_segmented(tmp_path / "x.stl")
    with pytest.raises(ShapeDataError, match="not a PartNet folder"):
        load_segmented(tmp_path)


def test_dispatch_npz(tmp_path):
    write_npz(tmp_path / "a.npz", boxes_mesh([((0, 0, 0), (1, 1, 1))]))
    assert load_segmented(tmp_path / "a.npz").n_parts == 1
