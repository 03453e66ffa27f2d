"""``splice import`` of files as modelling tools write them, on a tiny random network (``--no-fit``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from splice_apps.cli.main import main
from splice_core.file_format import load_shape
from splice_core.plugins import DISABLE_AUTOLOAD_ENV


@pytest.fixture(autouse=True)
def no_autoload(monkeypatch, one_torch_thread):
    monkeypatch.setenv(DISABLE_AUTOLOAD_ENV, "1")


def box_obj(boxes: list[tuple[str | None, list[tuple[tuple, tuple]]]]) -> str:
    """OBJ text: per entry a ``g``/``o`` line (None: none) and the boxes ``(centre, extents)`` after it."""
    vertices, lines, count = [], [], 0
    for statement, shapes in boxes:
        if statement is not None:
            lines.append(statement)
        for centre, extents in shapes:
            mesh = trimesh.creation.box(extents=extents)
            mesh.apply_translation(centre)
            vertices += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
            lines += [f"f {a + 1 + count} {b + 1 + count} {c + 1 + count}" for a, b, c in mesh.faces]
            count += len(mesh.vertices)
    return "\n".join(vertices + lines) + "\n"


SEAT = ((0, 0.05, 0), (0.5, 0.06, 0.5))
LEGS = [((x, -0.2, z), (0.05, 0.4, 0.05)) for x in (-0.2, 0.2) for z in (-0.2, 0.2)]


def run_import(path: Path, out: Path, checkpoint: Path, *options: str) -> int:
    return main(["import", str(path), "--out", str(out), "--checkpoint", str(checkpoint), "--no-fit", *options])


def test_repeated_groups_import_as_separate_parts_with_their_names(checkpoint, tmp_path, capsys):
    obj = tmp_path / "chair.obj"
    obj.write_text(
        box_obj([("o Seat.001", [SEAT])] + [(f"g leg_{k}" if k % 2 else "g leg", [leg]) for k, leg in enumerate(LEGS)])
    )
    out = tmp_path / "chair.shape.npz"
    assert run_import(obj, out, checkpoint) == 0
    shape = load_shape(out)
    assert shape.labels == ("seat", "leg", "leg", "leg", "leg")
    assert [p.name for p in shape] == ["Seat.001", "leg", "leg_1", "leg", "leg_3"]
    assert "only one part" not in capsys.readouterr().err
    assert main(["show", str(out)]) == 0
    assert "(named 'Seat.001')" in capsys.readouterr().out


def test_glb_node_names_become_selectable_labels(checkpoint, tmp_path):
    scene = trimesh.Scene()
    for name, (centre, extents) in zip(["Seat", "Leg.001", "Leg.002", "leg_3", "LEG-4"], [SEAT, *LEGS], strict=True):
        scene.add_geometry(
            trimesh.creation.box(extents=extents),
            node_name=name,
            geom_name=f"{name}-mesh",
            transform=trimesh.transformations.translation_matrix(centre),
        )
    glb = tmp_path / "chair.glb"
    scene.export(glb)
    out = tmp_path / "chair.shape.npz"
    assert run_import(glb, out, checkpoint) == 0
    shape = load_shape(out)
    assert sorted(shape.labels) == ["leg"] * 4 + ["seat"]
    session = tmp_path / "s.npz"
    assert main(["new", str(session), "--shape", str(out)]) == 0
    assert main(["edit", str(session), "move", "-p", "parts=leg", "-p", "offset=0,-0.05,0"]) == 0


def test_a_single_part_gets_a_hint_and_segment_components_finds_the_parts(checkpoint, tmp_path, capsys):
    obj = tmp_path / "stool.obj"
    obj.write_text(box_obj([(None, [SEAT, *LEGS])]))  # no groups at all
    out = tmp_path / "stool.shape.npz"
    assert run_import(obj, out, checkpoint) == 0
    err = capsys.readouterr().err
    assert "has only one part ('stool')" in err and "--segment components" in err
    assert len(load_shape(out)) == 1
    assert run_import(obj, out, checkpoint, "--segment", "components") == 0
    assert "only one part" not in capsys.readouterr().err
    shape = load_shape(out)
    assert shape.labels == ("component",) * 5 and [p.name for p in shape] == [f"component_{k}" for k in range(5)]
    centres = np.array([p.g.center for p in shape])
    assert len(np.unique(np.round(centres[:, 0], 2))) >= 2  # the parts sit apart


def test_split_components_splits_a_group_of_legs_and_merges_a_screw(checkpoint, tmp_path):
    screw = ((0.2, -0.2, 0.235), (0.01, 0.01, 0.01))  # 0.005 in front of a leg, touching nothing
    obj = tmp_path / "chair.obj"
    obj.write_text(box_obj([("g seat", [SEAT]), ("g legs", [*LEGS, screw])]))
    out = tmp_path / "chair.shape.npz"
    assert run_import(obj, out, checkpoint) == 0 and load_shape(out).labels == ("seat", "legs")
    assert run_import(obj, out, checkpoint, "--split-components") == 0
    assert load_shape(out).labels == ("seat",) + ("legs",) * 4
    assert run_import(obj, out, checkpoint, "--split-components", "--min-piece", "0") == 0
    assert load_shape(out).labels == ("seat",) + ("legs",) * 5  # the screw is a part of its own
    assert run_import(obj, out, checkpoint, "--split-components", "--min-piece", "1.5") == 2
