import threading

import numpy as np
import pytest
import trimesh

from splice_backends.eager import EagerBackend
from splice_core import Editor, InvalidValueError, PartIndexError, UnknownOpError, save_shape
from splice_core.errors import MissingServiceError
from splice_core.samples import geometric_chair
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel


def face_of(state, part):
    """Index of some face of ``part`` in the current mesh."""
    face_part = state.mesh().result.face_part
    return int(np.flatnonzero(face_part == part)[0])


def test_clicking_a_face_selects_its_part(state):
    for part in (0, 1, 3):
        assert state.select_face(face_of(state, part), version=state.version) == part
        assert state.selection == part
    snapshot = state.snapshot()
    assert snapshot["selection"] == 3 and snapshot["selection_label"] == "leg #3"


def test_a_click_on_a_mesh_an_edit_replaced_still_names_its_part(state):
    face = face_of(state, 1)
    state.select(0)
    state.apply("move", {"offset": [0.1, 0, 0]})
    assert state.select_face(face, version=0) == 1  # the click was on the mesh drawn before the move
    state.select(2)
    state.delete()
    leg_face = int(np.flatnonzero(state.mesh(state.editor.history.original).result.face_part == 2)[0])
    with pytest.raises(InvalidValueError, match="deleted"):
        state.select_face(leg_face, version=0)
    with pytest.raises(InvalidValueError, match="not in that mesh"):
        state.select_face(10**9)
    with pytest.raises(InvalidValueError, match="unknown or too old"):
        state.select_face(face, version=99)


def test_select_rejects_bad_and_deleted_parts(state):
    with pytest.raises(PartIndexError):
        state.select(99)
    with pytest.raises(InvalidValueError):
        state.select("seat")
    state.select(2)
    state.delete()
    assert state.selection is None
    with pytest.raises(InvalidValueError, match="deleted"):
        state.select(2)


def test_one_gizmo_drag_is_one_history_entry(state):
    state.select(1)
    before = state.shape[1].g.center.copy()
    assert state.transform("translate", 1, {"offset": [0.0, 0.1, 0.0]})
    assert len(state.editor.history.entries) == 1
    np.testing.assert_allclose(state.shape[1].g.center, before + [0, 0.1, 0])
    assert not state.transform("translate", 1, {"offset": [0, 0, 0]})  # a click on the gizmo: no entry
    half = np.deg2rad(20) / 2
    assert state.transform("rotate", 1, {"quaternion": [np.cos(half), np.sin(half), 0, 0]})
    assert state.transform("scale", 1, {"factors": [1, 1.5, 1]})
    assert [e.op for e in state.editor.history.entries] == ["move", "rotate", "scale"]
    np.testing.assert_allclose(state.shape[1].g.center, before + [0, 0.1, 0], atol=1e-12)  # rotation about its centre


def test_ops_default_to_the_selected_part(state):
    with pytest.raises(InvalidValueError, match="select a part"):
        state.apply("move", {"offset": [0.1, 0, 0]})
    state.select(4)
    state.apply("move", {"offset": "0,0.05,0"}, raw=True)
    entry = state.editor.history.entries[-1]
    assert entry.params["parts"] == [4] and entry.params["offset"] == [0.0, 0.05, 0.0]
    state.apply("scale", {"parts": "leg", "factors": "1.2", "frame": ""}, raw=True)  # empty = default
    assert state.editor.history.entries[-1].params["frame"] == "world"
    with pytest.raises(UnknownOpError):
        state.apply("explode", {})
    assert len(state.editor.history.entries) == 2  # refused edits change nothing


def test_copy_lands_beside_the_original_and_is_selected(state):
    state.select(0)
    state.copy()
    shape = state.shape
    assert len(shape) == 7 and state.selection == 6 and shape[6].label == "seat"
    gap = shape[6].g.center[0] - shape[0].g.center[0]
    assert gap > 2 * np.sqrt(3) * shape[0].g.radii[0]  # no overlap along x


def test_undo_redo_goto_and_the_mesh_cache(state):
    first = state.mesh()
    state.select(2)
    state.apply("move", {"offset": [0, -0.05, 0]})
    state.delete()
    assert state.selection is None and state.version == 2
    moved = state.mesh()
    assert moved is not first
    state.goto(0)
    assert state.version == 3 and state.editor.history.cursor == 0
    assert state.mesh() is first  # undo costs no decode
    state.redo()
    assert state.editor.history.cursor == 1
    state.goto(2)
    assert state.shape.n_valid == 5
    with pytest.raises(InvalidValueError):
        state.goto(7)
    history = state.snapshot()["history"]
    assert [e["op"] for e in history["entries"]] == ["move", "delete"] and history["cursor"] == 2


def test_mix_from_a_bundled_sample_and_a_file(state, tmp_path):
    name = state.add_source("sample:chair")
    assert name == "sample-chair" and state.add_source("sample:chair") == "sample-chair-2"
    state.mix(name, "back")
    assert len(state.shape) == 7 and state.selection == 6
    path = save_shape(geometric_chair(seed=3).replace_parts({}), tmp_path / "donor.shape.npz")
    donor = state.add_source(str(path))
    assert donor == "donor"
    state.select(1)
    state.mix(donor, [0], replace_selected=True)
    assert state.shape[1].label == "seat"
    names = [s["name"] for s in state.snapshot()["sources"]]
    assert {"original", "sample-chair", "donor"} <= set(names)
    with pytest.raises(InvalidValueError):
        state.add_source(str(tmp_path / "missing.npz"))


def test_save_and_export(state, tmp_path):
    state.select(1)
    state.apply("rotate", {"axis": [1, 0, 0], "degrees": -10})
    saved = state.save()
    reopened = Editor.open(saved)
    assert reopened.shape == state.shape and [e.op for e in reopened.history.entries] == ["rotate"]
    glb = state.export()
    loaded = trimesh.load(glb, force="mesh")
    assert len(loaded.faces) == state.mesh().n_faces
    assert state.export_bytes(".glb")[:4] == b"glTF"
    other = state.export(tmp_path / "shape.ply")
    assert other.suffix == ".ply" and state.snapshot()["export_path"] == str(other)


def test_an_empty_shape_has_no_mesh_and_nothing_to_export(state):
    for _ in range(6):
        state.select(state.shape.valid_indices[0])
        state.delete()
    assert state.mesh().result is None and state.mesh().n_faces == 0
    with pytest.raises(InvalidValueError, match="nothing to export"):
        state.export()


def test_snapshot_lists_ops_generically(state):
    ops = {op["name"]: op for op in state.snapshot()["ops"]}
    assert set(state.editor.ops) == set(ops)
    assert [p["name"] for p in ops["move"]["params"]] == ["parts", "offset"]


def test_decoding_does_not_block_editing(make_state):
    release = threading.Event()
    started = threading.Event()

    class SlowBackend:
        name = "slow"

        def __init__(self):
            from splice_backends.proxy import GaussianBoxBackend

            self.inner = GaussianBoxBackend()

        def field(self, shape, with_attention=True):
            started.set()
            assert release.wait(10)
            return self.inner.field(shape, with_attention)

    state = make_state(backend=SlowBackend(), resolution=16)
    worker = threading.Thread(target=state.mesh)
    worker.start()
    assert started.wait(10)
    state.select(0)
    state.apply("move", {"offset": [0.1, 0, 0]})  # while the decode is stuck
    assert state.snapshot()["version"] == 1
    release.set()
    worker.join(10)
    version, decoded = state.current_mesh()
    assert version == 1 and decoded.shape is state.shape


def test_a_tiny_random_model_decodes_and_reembeds_only_the_edited_part(make_state):
    backend = _tiny_backend(latent_dim=4)
    state = make_state(shape=geometric_chair(dim_z=4), backend=backend, resolution=16)
    state.mesh()
    assert backend.embedded_parts == 6
    state.select(3)
    state.apply("move", {"offset": [0.0, 0.02, 0.0]})
    decoded = state.mesh()
    assert backend.embedded_parts == 7  # only the moved leg was embedded again
    assert decoded.shape is state.shape


def test_resolution_is_checked(make_state):
    with pytest.raises(InvalidValueError):
        make_state(resolution=4)
    # 48 does not nest with the 16³ start; coarse-to-fine starts at 24³ instead.
    state = make_state(resolution=48)
    assert state.resolution == 48 and len(state.mesh().result.mesh.faces) > 0
    assert make_state(resolution=48, method="dense").resolution == 48


def _tiny_backend(latent_dim: int = 8):
    """An eager backend on a seeded random network of test size."""
    import torch

    torch.manual_seed(0)
    config = ModelConfig(
        voxel_resolution=8,
        latent_dim=latent_dim,
        encoder_feature_dim=16,
        pose_feature_dim=16,
        mixer_hidden_dim=16,
        embed_dim=16,
        width=16,
        heads=4,
        cross_attention_layers=2,
        point_frequencies=3,
        pose_frequencies=2,
    )
    return EagerBackend(SpliceModel(config).eval(), device="cpu")


def test_an_edit_re_decodes_only_the_stale_region(make_state):
    backend = _tiny_backend()
    state = make_state(shape=geometric_chair(dim_z=8), backend=backend, resolution=32, method="dense")
    first = state.mesh()
    state.select(3)
    state.apply("move", {"offset": [0.05, 0.0, 0.0]})
    update = state.mesh()
    assert 0 < update.result.grid_queries < first.result.grid_queries / 2
    state.undo()
    again = state.mesh()  # the shape before the edit is still cached: no decode at all
    assert again is first


def test_refine_from_the_editor_uses_the_diffusion_service(make_state):
    from tests.diffusion.diffusion_helpers import random_tiny_model

    state = make_state(shape=geometric_chair(dim_z=8), backend=_tiny_backend(), resolution=16)
    assert state.snapshot()["refine"] is False
    with pytest.raises(MissingServiceError, match="diffusion"):
        state.apply("refine", {"t": 50})
    assert len(state.editor.history.entries) == 0
    state.editor.services["diffusion"] = random_tiny_model()
    assert state.snapshot()["refine"] is True
    state.select(0)
    state.apply("refine", {"t": 50, "steps": 5, "keep_parts": [0]})
    after = state.shape
    assert state.snapshot()["history"]["entries"][-1]["op"] == "refine"
    assert after.parts[0] == geometric_chair(dim_z=8).parts[0]  # the held part is unchanged
    assert any(a != b for a, b in zip(after.parts[1:], geometric_chair(dim_z=8).parts[1:], strict=True))
    assert state.snapshot()["vary"] is True
    state.select(2)
    state.apply("vary", {"steps": 4})  # the selected part by default
    assert state.shape.parts[2].g == after.parts[2].g and state.shape.parts[2] != after.parts[2]
