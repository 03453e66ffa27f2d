"""Issue 18: "part centres end up 0.42 away from the same chair imported from .npz".

A real chair is written out as an OBJ with one ``g`` group per part and both files go
through ``splice import --no-fit`` (tiny random network). For a PartNet chair the two
agree. For a PSB chair the raw ``vertices`` of the ``.npz`` are in the benchmark's own,
arbitrary orientation (``psb_101`` lies on its side); only the ``.npz`` says so (its
``meta`` names the PSB model, whose rotation into y-up / front +z is in
``splice_neural/data/psb_orientation.py``), so an OBJ of those raw coordinates is imported
as lying on its side: the 0.42. The same chair written upright (the rotation the ``.npz``
import applies) imports to the same parts.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from splice_apps.cli.main import main
from splice_core.file_format import load_shape
from splice_core.plugins import DISABLE_AUTOLOAD_ENV
from splice_neural.data.canonical import file_rotation
from splice_neural.data.import_mesh import load_import_mesh
from splice_neural.data.load_npz import load_npz

#: The curated real set (see its README.md), beside the repository.
REAL_DATA = Path(__file__).resolve().parents[3] / "shared" / "data"
PARTNET_CHAIR = REAL_DATA / "chair" / "train" / "partnet_173.npz"
PSB_CHAIR = REAL_DATA / "chair" / "train" / "psb_101.npz"
#: "The same geometry must give the same parts through both paths, within 1e-3."
TOLERANCE = 1e-3

pytestmark = pytest.mark.skipif(not PSB_CHAIR.is_file(), reason=f"the real set is not in {REAL_DATA}")


@pytest.fixture(autouse=True)
def no_autoload(monkeypatch, one_torch_thread):
    monkeypatch.setenv(DISABLE_AUTOLOAD_ENV, "1")


def write_parts_obj(npz: Path, out: Path, rotation: np.ndarray | None = None) -> Path:
    """The real-set file's mesh as an OBJ, one ``g`` per part (its name's last component),
    in the file's own coordinates or rotated by ``rotation`` (new = R @ old)."""
    mesh = load_npz(npz)
    vertices = mesh.vertices if rotation is None else mesh.vertices @ np.asarray(rotation).T
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    for part, label in enumerate(mesh.part_labels):
        lines.append(f"g {label}")
        lines += [f"f {a} {b} {c}" for a, b, c in mesh.faces[mesh.face_part == part] + 1]
    out.write_text("\n".join(lines) + "\n")
    return out


def imported_centres(path: Path, checkpoint: Path, out: Path) -> np.ndarray:
    """(P, 3) part centres of ``splice import PATH --no-fit``."""
    assert main(["import", str(path), "--out", str(out), "--checkpoint", str(checkpoint), "--no-fit"]) == 0
    return np.array([part.g.center for part in load_shape(out)])


def mesh_centroids(path: Path) -> np.ndarray:
    """(P, 3) vertex centroids of each part of the mesh ``splice import`` encodes (canonical frame)."""
    mesh = load_import_mesh(path)
    return np.array(
        [mesh.vertices[np.unique(mesh.faces[mesh.face_part == k])].mean(axis=0) for k in range(mesh.n_parts)]
    )


def test_a_partnet_chair_imports_the_same_from_npz_and_from_obj(checkpoint, tmp_path):
    obj = write_parts_obj(PARTNET_CHAIR, tmp_path / "partnet_173.obj")
    from_npz = imported_centres(PARTNET_CHAIR, checkpoint, tmp_path / "npz.shape.npz")
    from_obj = imported_centres(obj, checkpoint, tmp_path / "obj.shape.npz")
    assert from_npz.shape == from_obj.shape == (6, 3)
    np.testing.assert_allclose(from_obj, from_npz, atol=TOLERANCE)
    npz_labels = load_shape(tmp_path / "npz.shape.npz").labels
    assert load_shape(tmp_path / "obj.shape.npz").labels == npz_labels


def test_a_psb_chair_written_in_its_raw_coordinates_is_imported_on_its_side(checkpoint, tmp_path):
    raw = write_parts_obj(PSB_CHAIR, tmp_path / "psb_101.obj")
    # The number: the OBJ of the raw coordinates misses the PSB orientation step.
    offsets = np.linalg.norm(mesh_centroids(raw) - mesh_centroids(PSB_CHAIR), axis=1)
    assert 0.4 < offsets.max() < 0.45
    rotation = file_rotation(PSB_CHAIR)
    assert not np.allclose(rotation, np.eye(3))  # the .npz import turns it upright; an OBJ cannot know
    upright = write_parts_obj(PSB_CHAIR, tmp_path / "psb_101_upright.obj", rotation)
    np.testing.assert_allclose(mesh_centroids(upright), mesh_centroids(PSB_CHAIR), atol=1e-6)
    from_npz = imported_centres(PSB_CHAIR, checkpoint, tmp_path / "npz.shape.npz")
    from_obj = imported_centres(upright, checkpoint, tmp_path / "obj.shape.npz")
    assert from_npz.shape == from_obj.shape == (8, 3)
    np.testing.assert_allclose(from_obj, from_npz, atol=TOLERANCE)
