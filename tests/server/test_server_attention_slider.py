"""The editor's attention view (GET /api/attention/P) and interpolation slider (POST /api/interpolate)."""

import base64
import json

import attrs
import numpy as np
import pytest

from splice_apps.server import EditorApp
from splice_backends.proxy import GaussianBoxBackend
from splice_core import Editor, PluginRegistry
from splice_core.errors import InvalidValueError, PartIndexError
from splice_core.samples import geometric_chair
from splice_neural.meshing.heat_scale import heat_colors


def post(app, path, body=None):
    return app.handle("POST", path, json.dumps(body or {}).encode(), "application/json")


def reference_chair():
    """The chair with its back moved up and back: something to interpolate towards."""
    editor = Editor(geometric_chair(), registry=PluginRegistry(autoload=False))
    return editor.apply("move", parts=[1], offset=[0.0, 0.05, -0.1])


class CountingBackend(GaussianBoxBackend):
    def __init__(self):
        super().__init__()
        self.fields = 0

    def field(self, shape, with_attention=True):
        self.fields += 1
        return super().field(shape, with_attention)


@pytest.fixture
def slider_state(make_state):
    state = make_state()
    state.editor.add_reference("ref", reference_chair())
    return state


def test_attention_of_a_part_at_the_mesh_vertices(make_state):
    backend = CountingBackend()
    state = make_state(backend=backend)
    version, back = state.attention(1)
    mesh = state.mesh().result.mesh
    assert version == 0 and back.shape == (len(mesh.vertices),) and back.dtype == np.float32
    assert back.min() >= 0.0 and back.max() <= 1.0
    on_back = np.flatnonzero(state.mesh().result.face_part == 1)
    assert back[mesh.faces[on_back]].mean() > 0.9  # the back's own surface attends to the back
    assert back[mesh.faces[state.mesh().result.face_part == 0]].mean() < 0.2
    _, seat = state.attention(0)
    np.testing.assert_allclose(back + seat <= 1.0 + 1e-5, True)
    calls = backend.fields
    state.attention(2)
    assert backend.fields == calls  # the mesh's weights are cached: another part costs nothing
    state.select(2)
    state.delete()
    with pytest.raises(InvalidValueError, match="deleted"):
        state.attention(2)
    with pytest.raises(PartIndexError):
        state.attention(99)
    assert state.attention(1)[0] == 1  # the new mesh's version


def test_attention_over_http(slider_state):
    app = EditorApp(slider_state)
    reply = app.handle("GET", "/api/attention/1")
    assert reply.status == 200
    payload = reply.json()
    weights = np.frombuffer(base64.b64decode(payload["attention"]), "<f4")
    colors = np.frombuffer(base64.b64decode(payload["colors"]), np.uint8).reshape(-1, 3)
    assert payload["n_vertices"] == len(weights) == len(colors) == app.handle("GET", "/api/mesh").json()["n_vertices"]
    np.testing.assert_array_equal(colors, heat_colors(weights)[:, :3])
    assert payload["part"] == 1 and payload["version"] == 0 and payload["max"] > 0.9
    assert payload["scale"][0] == "#440154" and len(payload["scale"]) == 9
    for bad in ("x", "-1", "1.5", "", "1/2"):
        assert app.handle("GET", f"/api/attention/{bad}").status in (400, 404), bad
    assert app.handle("GET", "/api/attention/99").status == 400


def test_a_slider_session_is_one_history_entry(slider_state):
    state = slider_state
    start = state.shape[1].g.center.copy()
    goal = state.editor.references["ref"][1].g.center
    with pytest.raises(InvalidValueError, match="select a part"):
        state.interpolate("ref", 0.5, pose=True)
    state.select(1)
    state.interpolate("ref", 0.5, pose=True)
    np.testing.assert_allclose(state.shape[1].g.center, (start + goal) / 2, atol=1e-12)
    entry = state.editor.history.entries[0]
    assert entry.op == "interpolate" and dict(entry.params)["towards"] == [1]  # the reference's back, by label
    state.interpolate("ref", 1.0, pose=True, replace=True)  # a second release of the same slider
    assert len(state.editor.history.entries) == 1 and state.editor.history.cursor == 1
    np.testing.assert_allclose(state.shape[1].g.center, goal, atol=1e-12)
    with pytest.raises(InvalidValueError):
        state.interpolate("ref", 2.0, pose=True, replace=True)  # refused: the last release stays
    assert len(state.editor.history.entries) == 1
    np.testing.assert_allclose(state.shape[1].g.center, goal, atol=1e-12)
    state.interpolate("ref", 0.25, pose=False, replace=True)  # another setting: a new entry
    assert len(state.editor.history.entries) == 2
    state.undo()
    state.undo()
    np.testing.assert_allclose(state.shape[1].g.center, start, atol=1e-12)


def test_the_reference_part_is_found_by_label(slider_state):
    state = slider_state
    state.select(4)  # the third leg goes towards the reference's third leg
    state.interpolate("ref", 0.3)
    assert dict(state.editor.history.entries[-1].params)["towards"] == [4]
    chair = geometric_chair()
    state.editor.add_reference("stool", chair.replace_parts({0: attrs.evolve(chair[0], label="stool")}))
    state.select(0)
    with pytest.raises(InvalidValueError, match="no part labelled 'seat'"):
        state.interpolate("stool", 0.5)
    state.interpolate("stool", 0.5, towards=0)  # an explicit reference part
    with pytest.raises(InvalidValueError, match="no source"):
        state.interpolate("nope", 0.5)


def test_interpolate_over_http(slider_state):
    app = EditorApp(slider_state)
    post(app, "/api/select", {"part": 1})
    reply = post(app, "/api/interpolate", {"source": "ref", "t": 0.5, "pose": True})
    assert reply.status == 200
    assert reply.json()["state"]["history"]["entries"][0]["op"] == "interpolate"
    reply = post(app, "/api/interpolate", {"source": "ref", "t": 1, "pose": True, "replace": True})
    assert len(reply.json()["state"]["history"]["entries"]) == 1
    for body in (
        {"source": "ref"},
        {"source": "ref", "t": "0.5"},
        {"source": "ref", "t": True},
        {"source": "ref", "t": 10**400},
        {"source": "ref", "t": 1.5},
        {"source": 3, "t": 0.5},
        {"source": "ref", "t": 0.5, "towards": -1},
    ):
        assert post(app, "/api/interpolate", body).status == 400, body
