"""The editor's preview decoder: a faster mesh at once, the final one when it is ready."""

import base64
import json

import numpy as np
import pytest

from splice_apps.server import EditorApp
from splice_backends.proxy import GaussianBoxBackend
from splice_core import InvalidValueError


class CountingBackend(GaussianBoxBackend):
    """The box proxy, counting the shapes it was asked to decode."""

    def __init__(self, width: float) -> None:
        super().__init__(width)
        self.fields = 0

    def field(self, shape, with_attention=True):
        self.fields += 1
        return super().field(shape, with_attention)


@pytest.fixture
def pair():
    # Different edge softness: the two decoders' logits differ, so a test can tell them apart.
    return CountingBackend(width=0.02), CountingBackend(width=0.08)


@pytest.fixture
def previewing(make_state, pair):
    final, preview = pair
    return make_state(backend=final, preview_backend=preview, preview_label="fast")


def test_a_preview_comes_from_the_preview_decoder_until_the_final_mesh_exists(previewing, pair):
    final, preview = pair
    version, shown = previewing.current_mesh("preview")
    assert version == 0 and shown.quality == "preview" and shown.n_faces > 0
    assert preview.fields > 0 and final.fields == 0
    _, done = previewing.current_mesh()
    assert done.quality == "final" and final.fields > 0
    assert not np.allclose(done.result.grid.volume, shown.result.grid.volume)  # two decoders' fields
    # Once the main decoder has the shape, a preview request gets its mesh.
    assert previewing.current_mesh("preview")[1] is done
    assert previewing.snapshot()["preview"] == "fast"


def test_after_an_edit_the_preview_is_new_and_undo_returns_the_cached_final(previewing):
    _, before = previewing.current_mesh()
    previewing.select(1)
    previewing.apply("move", {"offset": [0.0, 0.0, 0.1]})
    version, shown = previewing.current_mesh("preview")
    assert version == 1 and shown.quality == "preview" and shown.shape is previewing.shape
    previewing.undo()
    assert previewing.current_mesh("preview")[1] is before


def test_a_click_on_a_preview_names_the_part_of_the_preview_face(previewing):
    _, shown = previewing.current_mesh("preview")
    previewing.current_mesh()  # the final mesh arrives; its faces are numbered otherwise
    face = int(np.flatnonzero(shown.result.face_part == 2)[0])
    assert previewing.select_face(face, version=0, quality="preview") == 2
    with pytest.raises(InvalidValueError, match="quality"):
        previewing.select_face(face, version=0, quality="draft")


def test_without_a_preview_decoder_every_mesh_is_final(state):
    assert state.current_mesh("preview")[1].quality == "final"
    assert state.snapshot()["preview"] is None
    with pytest.raises(InvalidValueError, match="quality"):
        state.mesh(quality="draft")


def test_the_api_serves_previews_and_refuses_unknown_qualities(previewing):
    app = EditorApp(previewing)
    preview = app.handle("GET", "/api/mesh", query="quality=preview").json()
    assert preview["quality"] == "preview" and preview["version"] == 0
    face_part = np.frombuffer(base64.b64decode(preview["face_part"]), "<i4")
    face = int(np.flatnonzero(face_part == 3)[0])
    body = json.dumps({"face": face, "version": 0, "quality": "preview"}).encode()
    assert app.handle("POST", "/api/select", body, "application/json").json()["state"]["selection"] == 3
    assert app.handle("GET", "/api/mesh").json()["quality"] == "final"
    bad = app.handle("GET", "/api/mesh", query="quality=draft")
    assert bad.status == 400 and "quality" in bad.json()["error"]


def test_the_preview_decoder_must_read_the_main_decoders_codes(tmp_path):
    from splice_apps.server.backends import BackendChoice, build_preview
    from splice_backends.eager import EagerBackend
    from splice_neural.model.checkpoint import save_checkpoint
    from splice_neural.model.shared_codes import code_mismatch
    from tests.tiny_models import tiny_model

    main_model = tiny_model(seed=0)
    main = BackendChoice(EagerBackend(main_model, device="cpu"), "eager · checkpoint", model=main_model)
    same_codes = tiny_model(seed=5, width=8)
    same_codes.encoder.load_state_dict(main_model.encoder.state_dict())
    same_codes.mixer.load_state_dict(main_model.mixer.state_dict())
    assert code_mismatch(main_model, same_codes) is None
    save_checkpoint(same_codes, same_codes.config, tmp_path / "student")
    choice, line = build_preview(main, "eager", tmp_path / "student", checkpoint=tmp_path / "main")
    assert choice.model.config.width == 8 and "student" in line and "student" in choice.label
    other = tiny_model(seed=1)
    assert "encoder differs" in code_mismatch(main_model, other)
    save_checkpoint(other, other.config, tmp_path / "other")
    with pytest.raises(InvalidValueError, match="does not read the main checkpoint's codes.*encoder"):
        build_preview(main, "eager", tmp_path / "other")
    assert "8 numbers" in code_mismatch(tiny_model(latent_dim=6), main_model)
    assert build_preview(main, "eager", "none")[0] is None
    # Only the bundled default gets the bundled fast decoder unasked.
    choice, line = build_preview(main, "eager", None, checkpoint=tmp_path / "main")
    assert choice is None and "--preview" in line


def test_the_bundled_default_previews_with_the_bundled_fast_decoder():
    from splice_apps.server.backends import build_backend, build_preview

    main = build_backend("eager", latent_dim=128, checkpoint=None, device="cpu")
    choice, line = build_preview(main, "eager", None, device="cpu")
    assert choice is not None and choice.label.endswith("fast") and "fast" in line
    assert choice.model.config.width < main.model.config.width
