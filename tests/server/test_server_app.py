import base64
import http.client
import json
import re

import numpy as np
import pytest

from splice_apps.server import EditorApp, EditorServer
from splice_apps.server.server import is_loopback


def post(app, path, body=None):
    return app.handle("POST", path, json.dumps(body or {}).encode(), "application/json")


@pytest.fixture
def app(state):
    return EditorApp(state)


def test_the_page_and_its_assets_are_served_offline(app):
    page = app.handle("GET", "/")
    assert page.status == 200 and page.content_type.startswith("text/html")
    assert b"/static/js/main.js" in page.body
    for asset in ("js/main.js", "js/viewer.js", "js/panels.js", "js/api.js", "style.css"):
        response = app.handle("GET", f"/static/{asset}")
        assert response.status == 200, asset
        assert b"http://" not in response.body and b"https://" not in response.body, f"{asset} names a remote address"
    assert b"http" not in page.body
    bundle = app.handle("GET", "/static/vendor/three-bundle.min.js")
    assert bundle.status == 200 and bundle.content_type == "text/javascript"
    assert not re.search(rb"""(import|from)\s*\(?\s*["']https?:""", bundle.body), "the bundle imports remote code"
    viewer = app.handle("GET", "/static/js/viewer.js").body.decode()
    assert "from '../vendor/three-bundle.min.js'" in viewer


@pytest.mark.parametrize("path", ["/static/../app.py", "/static/%2e%2e/app.py", "/static/nope.js", "/elsewhere"])
def test_nothing_outside_the_static_folder_is_served(app, path):
    assert app.handle("GET", path).status == 404


def test_an_edit_round_trip_through_the_api(app, state):
    mesh = app.handle("GET", "/api/mesh").json()
    face_part = np.frombuffer(base64.b64decode(mesh["face_part"]), "<i4")
    assert len(face_part) == mesh["n_faces"] > 0 and mesh["version"] == 0
    assert len(np.frombuffer(base64.b64decode(mesh["vertices"]), "<f4")) == 3 * mesh["n_vertices"]
    face = int(np.flatnonzero(face_part == 1)[0])
    reply = post(app, "/api/select", {"face": face, "version": 0}).json()
    assert reply["state"]["selection"] == 1
    reply = post(app, "/api/transform", {"mode": "translate", "part": 1, "delta": {"offset": [0, 0, 0.1]}}).json()
    assert reply["applied"] and reply["state"]["version"] == 1
    assert reply["state"]["history"]["entries"][0]["op"] == "move"
    assert app.handle("GET", "/api/mesh").json()["version"] == 1
    reply = post(app, "/api/undo").json()
    assert reply["state"]["history"]["cursor"] == 0 and reply["state"]["history"]["can_redo"]
    assert post(app, "/api/redo").json()["state"]["history"]["cursor"] == 1
    assert post(app, "/api/goto", {"cursor": 0}).json()["state"]["history"]["cursor"] == 0
    post(app, "/api/select", {"part": 0})
    assert post(app, "/api/copy").json()["state"]["selection"] == 6
    assert post(app, "/api/delete").json()["state"]["parts"][6]["valid"] is False
    reply = post(app, "/api/apply", {"op": "scale", "params": {"parts": "leg", "factors": "1,1.2,1"}, "raw": True})
    assert reply.status == 200 and reply.json()["state"]["history"]["entries"][-1]["op"] == "scale"


def test_mix_sources_save_and_export(app, state, tmp_path):
    name = post(app, "/api/sources", {"spec": "sample:chair"}).json()["source"]
    reply = post(app, "/api/mix", {"source": name, "take": "back"}).json()
    assert len(reply["state"]["parts"]) == 7
    saved = post(app, "/api/save", {"path": str(tmp_path / "s.session.npz")}).json()["saved"]
    assert saved.endswith("s.session.npz") and (tmp_path / "s.session.npz").is_file()
    assert post(app, "/api/export", {}).json()["exported"] == str((tmp_path / "edit.glb").resolve())
    download = app.handle("GET", "/api/export.glb")
    assert download.status == 200 and download.body[:4] == b"glTF"
    assert ("Content-Disposition", 'attachment; filename="splice-shape.glb"') in download.headers


@pytest.mark.parametrize(
    ("path", "body", "status"),
    [
        ("/api/select", {"part": 99}, 400),
        ("/api/select", {}, 400),
        ("/api/transform", {"mode": "translate", "part": 0}, 400),
        ("/api/transform", {"mode": "warp", "part": 0, "delta": {}}, 400),
        ("/api/apply", {"op": "explode"}, 400),
        ("/api/apply", {"op": "move", "params": {"parts": 0, "offset": "nan,0,0"}, "raw": True}, 400),
        ("/api/undo", {}, 409),
        ("/api/mix", {"source": "nowhere", "take": 0}, 400),
        ("/api/sources", {"spec": "/no/such/file.npz"}, 403),
        ("/api/sources", {"spec": "missing.npz"}, 400),
        ("/api/save", {"path": "/proc/no/such/dir/x.npz"}, 403),
        ("/api/save", {"path": "no/such/dir/x.session.npz"}, 400),
        ("/api/goto", {"cursor": "1"}, 400),
        ("/api/teleport", {}, 404),
    ],
)
def test_bad_requests_name_the_problem_and_change_nothing(app, state, path, body, status):
    response = post(app, path, body)
    assert response.status == status
    assert response.json()["error"]
    assert state.version == 0 and state.editor.history.cursor == 0


def test_posts_must_be_json(app):
    assert app.handle("POST", "/api/undo", b"{}", "text/plain").status == 415
    assert app.handle("POST", "/api/select", b"not json", "application/json").status == 400
    assert app.handle("POST", "/api/select", b"[1]", "application/json").status == 400
    assert app.handle("DELETE", "/api/state").status == 405


def test_unexpected_failures_are_500_and_the_server_keeps_going(app, state, monkeypatch):
    monkeypatch.setattr(state, "undo", lambda: 1 / 0)
    assert post(app, "/api/undo").status == 500
    assert app.handle("GET", "/api/state").status == 200


def test_the_real_server_binds_loopback_and_checks_the_host_header(app):
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("example.org")
    with EditorServer(app, port=0) as server:
        assert server.url == f"http://127.0.0.1:{server.port}/?token={server.token}"
        token = {"X-Splice-Token": server.token}
        connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
        connection.request("GET", "/api/state?x=1", headers=token)
        response = connection.getresponse()
        assert response.status == 200 and json.loads(response.read())["version"] == 0
        connection.request(
            "POST", "/api/select", body=b'{"part": 1}', headers={**token, "Content-Type": "application/json"}
        )
        response = connection.getresponse()
        assert json.loads(response.read())["state"]["selection"] == 1
        connection.request("GET", "/api/state", headers={**token, "Host": "evil.example:80"})
        response = connection.getresponse()
        response.read()
        assert response.status == 421
        connection.close()


#: Values of every JSON type and the edges of each (huge, tiny, empty, nested, wrong shape).
ODD_VALUES = [None, True, -1, 0, 2**70, 1e308, -1e308, 1e-320, "x", "", "*", "nan", "inf", "1,2,3", [], [1], [[1]],
              [1, 2, 3], [1e308, 1e308, 1e308], [1, 0, 0, 0], {}, {"a": 1}, ["*"], "original", "center"]  # fmt: skip


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # NumPy on 1e308 values, not the server
def test_no_parameter_value_of_any_op_gives_a_500(app, state):
    # As JSON values, and (scalars only) as typed text the way the page's op form sends them.
    cases = [(v, False) for v in ODD_VALUES] + [(v, True) for v in ODD_VALUES if not isinstance(v, list | dict)]
    for name, op in sorted(state.editor.ops.items()):
        for param in (p["name"] for p in op.describe()):
            for value, raw in cases:
                params = {param: value} if param == "parts" else {"parts": [1], param: value}
                response = post(app, "/api/apply", {"op": name, "params": params, "raw": raw})
                assert response.status < 500, (name, params, raw, response.body)
                if response.status == 200:
                    post(app, "/api/goto", {"cursor": 0})
                else:
                    assert response.json()["error"]
