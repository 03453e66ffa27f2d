"""Real-world files in: OBJ objects/groups and GLB nodes as written, labels from names,
connected components (split, tiny pieces merged; whole-mesh segmentation)."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
import trimesh
from splice_data_testlib import box

from splice_core.errors import InvalidValueError
from splice_neural.data.components import COMPONENT_LABEL, segment_components, split_components
from splice_neural.data.errors import ShapeDataError
from splice_neural.data.import_mesh import load_import_mesh
from splice_neural.data.load_trimesh import load_trimesh_parts
from splice_neural.data.part_names import FALLBACK_LABEL, normalize_label
from splice_neural.data.segmented_mesh import SegmentedMesh


def obj_text(groups: list[tuple[str | None, list[tuple[np.ndarray, np.ndarray]]]], soup: bool = False) -> str:
    """OBJ text: per entry a ``g``/``o`` line (``"g leg"``; None writes none) and its boxes' faces.

    With ``soup`` every triangle gets its own three vertices (as exporters that split
    vertices along seams write them), so only positions tell which faces touch.
    """
    vertices, lines, count = [], [], 0
    for statement, meshes in groups:
        if statement is not None:
            lines.append(statement)
        for v, f in meshes:
            if soup:
                v, f = v[f].reshape(-1, 3), np.arange(3 * len(f)).reshape(-1, 3)
            vertices.extend(f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v)
            lines.extend(f"f {a + 1 + count} {b + 1 + count} {c + 1 + count}" for a, b, c in f)
            count += len(v)
    return "\n".join(vertices + lines) + "\n"


def leg(x: float, size: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    return box((x, 0, 0), (x + size, 1, size))


def part_vertices(mesh: SegmentedMesh, part: int) -> np.ndarray:
    return mesh.vertices[np.unique(mesh.part_faces(part))]


# --------------------------------------------------------------------------- names
@pytest.mark.parametrize(
    ("name", "label"),
    [
        ("leg_4", "leg"),
        ("Leg.001", "leg"),
        ("leg 3", "leg"),
        ("LEG-2", "leg"),
        ("leg4", "leg"),
        ("leg", "leg"),
        ("Leg_2.001", "leg"),  # a numbered copy of a numbered copy
        ("  Seat  ", "seat"),
        ("Back Rest.003", "back_rest"),
        ("back-rest", "back_rest"),
        ("leg_4_left", "leg_4_left"),  # digits inside a name stay
        ("Arm.L", "arm_l"),
        ("001", FALLBACK_LABEL),
        ("", FALLBACK_LABEL),
        ("_7_", FALLBACK_LABEL),
    ],
)
def test_labels_are_normalised_from_names(name, label):
    assert normalize_label(name) == label


def test_part_names_must_match_the_parts():
    v, f = box((0, 0, 0), (1, 1, 1))
    assert SegmentedMesh(v, f, np.zeros(12), ["a"], part_names=["A.001"]).part_names == ("A.001",)
    with pytest.raises(ShapeDataError, match="2 part names for 1 parts"):
        SegmentedMesh(v, f, np.zeros(12), ["a"], part_names=["a", "b"])


# --------------------------------------------------------------------------- OBJ
def test_every_obj_group_statement_is_a_part_even_when_names_repeat(tmp_path):
    groups = [("o Seat", [box((0, 1, 0), (2, 1.1, 1))])] + [("g leg", [leg(0.4 * k)]) for k in range(5)]
    path = tmp_path / "chair.obj"
    path.write_text(obj_text(groups))
    mesh = load_trimesh_parts(path)
    assert mesh.part_labels == ("seat",) + ("leg",) * 5
    assert mesh.part_names == ("Seat",) + ("leg",) * 5
    for k in range(5):  # each leg is its own box
        np.testing.assert_allclose(part_vertices(mesh, 1 + k)[:, 0].min(), 0.4 * k)


def test_obj_names_are_normalised_and_empty_statements_are_no_parts(tmp_path):
    groups = [
        (None, [box((5, 0, 0), (6, 1, 1))]),  # before any statement: named after the file
        ("o Chair", []),  # an object whose faces all follow a group line
        ("g Leg.001", [leg(0)]),
        ("g leg_2", [leg(1)]),
        ("g", []),  # back to the default group, no faces
        ("g LEG-3", [leg(2)]),
    ]
    path = tmp_path / "stool_7.obj"
    path.write_text(obj_text(groups))
    mesh = load_trimesh_parts(path)
    assert mesh.part_names == ("stool_7", "Leg.001", "leg_2", "LEG-3")
    assert mesh.part_labels == ("stool", "leg", "leg", "leg")


# --------------------------------------------------------------------------- GLB
def test_glb_nodes_are_parts_with_their_world_transform(tmp_path):
    scene = trimesh.Scene()
    lift = trimesh.transformations.translation_matrix([0.0, 2.0, 0.0])
    scene.graph.update(frame_from=scene.graph.base_frame, frame_to="frame", matrix=lift)
    scene.add_geometry(
        trimesh.creation.box((1.0, 0.1, 1.0)), node_name="Seat", geom_name="slab", parent_node_name="frame"
    )
    names = ["Leg.001", "leg_2", "LEG-3", "leg 4"]
    corners = [(0.4, 0.4), (-0.4, 0.4), (0.4, -0.4), (-0.4, -0.4)]
    turn = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    for name, (x, z) in zip(names, corners, strict=True):
        place = trimesh.transformations.translation_matrix([x, -0.5, z]) @ turn
        scene.add_geometry(
            trimesh.creation.box((0.3, 1.0, 0.1)),
            node_name=name,
            geom_name=f"{name}-mesh",
            parent_node_name="frame",
            transform=place,
        )
    path = tmp_path / "chair.glb"
    scene.export(path)
    mesh = load_trimesh_parts(path)
    assert sorted(mesh.part_names) == sorted([*names, "Seat"])
    assert sorted(mesh.part_labels) == ["leg"] * 4 + ["seat"]
    for name, (x, z) in zip(names, corners, strict=True):
        points = part_vertices(mesh, mesh.part_names.index(name))
        np.testing.assert_allclose(points.mean(axis=0), [x, 1.5, z], atol=1e-6)  # parent lift + own place
        np.testing.assert_allclose(np.ptp(points, axis=0), [0.1, 1.0, 0.3], atol=1e-6)  # turned 90° about y
    np.testing.assert_allclose(part_vertices(mesh, mesh.part_names.index("Seat")).mean(axis=0), [0, 2, 0], atol=1e-6)


def _glb_json(data: bytes) -> tuple[dict, bytes]:
    length = struct.unpack("<I", data[12:16])[0]
    return json.loads(data[20 : 20 + length]), data[20 + length :]


def _glb(document: dict, rest: bytes) -> bytes:
    text = json.dumps(document).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<I", len(text)) + b"JSON" + text + rest
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


def test_a_glb_mesh_of_several_primitives_is_one_part(tmp_path):
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box((1, 0.1, 1)), node_name="Seat", geom_name="seat")
    move = trimesh.transformations.translation_matrix([0.0, -0.5, 0.0])
    scene.add_geometry(trimesh.creation.box((0.1, 1, 0.1)), node_name="Legs", geom_name="legs", transform=move)
    document, rest = _glb_json(scene.export(file_type="glb"))
    legs = next(node for node in document["nodes"] if node.get("name") == "Legs")
    primitive = document["meshes"][legs["mesh"]]["primitives"][0]
    document["meshes"][legs["mesh"]]["primitives"].append(dict(primitive))  # a second primitive, same data
    path = tmp_path / "two.glb"
    path.write_bytes(_glb(document, rest))
    mesh = load_trimesh_parts(path)
    assert sorted(mesh.part_names) == ["Legs", "Seat"] and mesh.n_parts == 2
    legs_part = mesh.part_names.index("Legs")
    assert len(mesh.part_faces(legs_part)) == 24  # both primitives
    np.testing.assert_allclose(part_vertices(mesh, legs_part).mean(axis=0), [0, -0.5, 0], atol=1e-6)


# --------------------------------------------------------------------------- components
def legs_in_one_group(tmp_path, soup: bool = True):
    """One group ``Legs`` of four legs and a tiny cube touching the third one's side."""
    tiny = box((0.85, 0.5, 0.04), (0.87, 0.52, 0.06))  # 0.05 from leg 2's face at x = 0.9 ... 1.0
    path = tmp_path / "legs.obj"
    path.write_text(obj_text([("g Legs", [leg(0.0), leg(0.45), leg(0.9), tiny, leg(1.35)])], soup=soup))
    return load_trimesh_parts(path)


@pytest.mark.parametrize("soup", [False, True])
def test_split_components_merges_tiny_pieces_into_the_nearest(tmp_path, soup):
    mesh = legs_in_one_group(tmp_path, soup=soup)
    assert mesh.n_parts == 1
    split = split_components(mesh)
    assert split.n_parts == 4 and split.part_labels == ("legs",) * 4 and split.part_names == ("Legs",) * 4
    counts = np.bincount(split.face_part)
    assert counts.tolist() == [12, 12, 24, 12]  # the tiny cube went to its neighbour, leg 2
    np.testing.assert_allclose(part_vertices(split, 2)[:, 0].min(), 0.85)
    kept = split_components(mesh, min_fraction=0.0)  # nothing is tiny: five pieces
    assert np.bincount(kept.face_part).tolist() == [12, 12, 12, 12, 12]
    assert split_components(split).face_part.tolist() == split.face_part.tolist()  # already split
    with pytest.raises(InvalidValueError, match="min piece fraction"):
        split_components(mesh, min_fraction=1.0)


def test_segment_components_ignores_the_files_parts(tmp_path):
    path = tmp_path / "two.obj"
    path.write_text(obj_text([("g top", [box((0, 1.05, 0), (1, 1.15, 1)), leg(0)]), ("g other", [leg(0.8)])]))
    mesh = segment_components(load_trimesh_parts(path))
    assert mesh.part_labels == (COMPONENT_LABEL,) * 3
    assert mesh.part_names == ("component_0", "component_1", "component_2")


def test_load_import_mesh_canonical_and_options(tmp_path, monkeypatch):
    mesh = legs_in_one_group(tmp_path)
    path = tmp_path / "legs.obj"
    plain = load_import_mesh(path)
    assert plain.n_parts == 1 and np.all(np.abs(plain.vertices) <= 0.5 + 1e-9)
    assert load_import_mesh(path, split=True).n_parts == 4
    segmented = load_import_mesh(path, segment="components", min_piece_fraction=0.0)
    assert segmented.n_parts == 5 and segmented.part_labels[0] == COMPONENT_LABEL
    assert np.allclose(segmented.bounds(), plain.bounds()) and mesh.n_parts == 1
    with pytest.raises(InvalidValueError, match="segment: expected one of"):
        load_import_mesh(path, segment="magic")
    monkeypatch.setattr("splice_neural.data.import_mesh.MAX_PARTS", 3)
    with pytest.raises(ShapeDataError, match="4 parts, more than the 3"):
        load_import_mesh(path, split=True)
