"""The editor's import (``POST /api/import``): an uploaded OBJ/GLB/PLY becomes a new session.

The network is the tiny random one (``tests/tiny_models.py``), the decoder the box
proxy, so an import takes well under a second; the files are written by the tests.
"""

from __future__ import annotations

import argparse
import contextlib
import http.client
import json
import socket
import threading

import anyio
import pytest
import trimesh

from splice_apps.cli import cmd_mesh
from splice_apps.server import EditorApp, EditorServer, ServerLimits
from splice_apps.server.import_request import MAX_FIT_SECONDS, parse_import_query, safe_stem
from splice_apps.server.limits import BodyLimit
from splice_apps.server.mesh_import import MeshImporter
from splice_core import Editor
from splice_core.errors import InvalidValueError
from splice_neural.fit_budget import DEFAULT_FIT_SECONDS
from splice_neural.fitting import FitConfig
from tests.tiny_models import tiny_model

OCTET = "application/octet-stream"
SEAT = ((0.0, 0.05, 0.0), (0.5, 0.06, 0.5))
LEGS = [((x, -0.2, z), (0.05, 0.4, 0.05)) for x in (-0.2, 0.2) for z in (-0.2, 0.2)]


def boxes_obj(groups: list[tuple[str | None, list[tuple[tuple, tuple]]]]) -> bytes:
    """OBJ bytes: per entry a ``g NAME`` line (None: none) and the boxes ``(centre, extents)`` after it."""
    vertices, lines = [], []
    for name, boxes in groups:
        if name is not None:
            lines.append(f"g {name}")
        for centre, extents in boxes:
            mesh = trimesh.creation.box(extents=extents)
            mesh.apply_translation(centre)
            base = len(vertices)
            vertices += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
            lines += [f"f {a + 1 + base} {b + 1 + base} {c + 1 + base}" for a, b, c in mesh.faces]
    return ("\n".join(vertices + lines) + "\n").encode()


#: A stool: a seat and one group holding four legs (``split=1`` makes five parts).
STOOL = boxes_obj([("seat", [SEAT]), ("legs", LEGS)])


@pytest.fixture(autouse=True)
def single_thread(one_torch_thread):
    """Tiny tensors: one torch thread (see tests/conftest.py)."""


@pytest.fixture
def importer():
    return MeshImporter(lambda: tiny_model(seed=3))


@pytest.fixture
def app(state, importer):
    return EditorApp(state, importer=importer)


def upload(app, data: bytes, query: str, content_type: str = OCTET):
    return app.handle("POST", "/api/import", data, content_type, query)


def test_an_obj_opens_as_a_new_session_saved_beside_the_old_one(app, state, tmp_path):
    state.select(1)
    state.apply("move", {"offset": [0, 0.05, 0]})
    old_version, old_shape = state.version, state.shape
    assert app.snapshot()["unsaved"]
    reply = upload(app, STOOL, "name=stool.obj&fit=0")
    assert reply.status == 200, reply.json()
    body = reply.json()
    imported, snapshot = body["imported"], body["state"]
    assert imported["file"] == "stool.obj" and imported["parts"] == 2 and imported["fit"] is None
    assert imported["session"] == str(tmp_path / "stool.session.npz")
    assert [p["label"] for p in snapshot["parts"]] == ["seat", "legs"]
    assert snapshot["history"]["entries"] == [] and snapshot["selection"] is None
    assert snapshot["version"] > old_version and not snapshot["unsaved"]
    assert snapshot["session_path"] == imported["session"] and snapshot["export_path"].endswith("stool.glb")
    # Saved at once, and opens again as the same shape with no edits.
    reopened = Editor.open(tmp_path / "stool.session.npz")
    assert len(reopened.history.entries) == 0 and reopened.shape == state.shape
    assert state.shape.metadata["source"] == "stool.obj" and state.shape.metadata["name"] == "stool"
    # The new session's original is the import; what the old one showed is a mix source.
    references = state.editor.references
    assert references["original"] is state.shape and references["edit"] is old_shape
    assert "fit_steps" not in state.shape.metadata
    assert app.handle("GET", "/api/mesh").json()["version"] == snapshot["version"]


def test_the_options_reach_the_reader_and_the_fit(app, state):
    reply = upload(app, STOOL, "name=stool.obj&split=1&fit=0.3").json()
    assert reply["imported"]["parts"] == 5
    assert [p["label"] for p in reply["state"]["parts"]] == ["seat"] + ["legs"] * 4
    fit = reply["imported"]["fit"]
    optimising = fit["seconds"] - fit["judge_seconds"]  # the budget bounds this; judging comes after
    assert fit["steps"] >= 1 and 0 < optimising < 5 and fit["stopped"] in ("time", "stalled")
    meta = state.shape.metadata
    assert float(meta["fit_budget_seconds"]) == 0.3 and int(meta["fit_steps"]) == fit["steps"]
    assert fit["kept"] == meta["fit_kept"] and fit["verdict"].startswith("kept the")
    one_group = boxes_obj([(None, [SEAT, *LEGS])])
    single = upload(app, one_group, "name=stool2.obj&fit=0").json()["imported"]
    assert single["parts"] == 1 and "connected components" in single["note"]
    reply = upload(app, one_group, "name=stool2.obj&segment=components&fit=0").json()
    assert reply["imported"]["parts"] == 5 and reply["imported"]["note"] is None
    assert {p["label"] for p in reply["state"]["parts"]} == {"component"}


def test_ply_and_glb_files_import(app, state):
    mesh = trimesh.util.concatenate([trimesh.creation.box(extents=e).apply_translation(c) for c, e in [SEAT, *LEGS]])
    reply = upload(app, mesh.export(file_type="ply"), "name=scan.ply&segment=components&fit=0")
    assert reply.status == 200 and reply.json()["imported"]["parts"] == 5
    scene = trimesh.Scene()
    names = ["Seat", "Leg.001", "Leg.002", "Leg.003", "Leg.004"]
    for name, (centre, extents) in zip(names, [SEAT, *LEGS], strict=True):
        scene.add_geometry(
            trimesh.creation.box(extents=extents),
            node_name=name,
            transform=trimesh.transformations.translation_matrix(centre),
        )
    reply = upload(app, scene.export(file_type="glb"), "name=chair.glb&fit=0")
    assert reply.status == 200
    assert sorted(p["label"] for p in reply.json()["state"]["parts"]) == ["leg"] * 4 + ["seat"]


def test_an_import_never_replaces_a_file(app, state, tmp_path):
    (tmp_path / "stool.glb").write_bytes(b"the user's own mesh")
    first = upload(app, STOOL, "name=stool.obj&fit=0").json()["imported"]["session"]
    second = upload(app, STOOL, "name=stool.obj&fit=0").json()["imported"]["session"]
    assert first == str(tmp_path / "stool-2.session.npz") and second == str(tmp_path / "stool-3.session.npz")
    assert (tmp_path / "stool.glb").read_bytes() == b"the user's own mesh"
    assert state.export_path == tmp_path / "stool-3.glb"
    # The file's name cannot lead anywhere: only a safe stem of its base name is used.
    reply = upload(app, STOOL, "name=..%2F..%2Fevil%20name%3B.obj&fit=0").json()
    assert reply["imported"]["session"] == str(tmp_path / "evil_name.session.npz")
    assert safe_stem("...") == "imported" and safe_stem("Sofa (2)") == "Sofa_2"


@pytest.mark.parametrize(
    ("data", "query", "content_type", "status", "message"),
    [
        (STOOL, "name=stool.stl", OCTET, 400, "is not one of .glb, .obj, .ply"),
        (STOOL, "name=stool.gltf", OCTET, 400, "export a .glb"),
        (STOOL, "name=stool", OCTET, 400, "is not one of"),
        (STOOL, "fit=0", OCTET, 400, "give the file's name"),
        (STOOL, "name=a.obj&colour=red", OCTET, 400, "unknown option 'colour'"),
        (STOOL, "name=a.obj&name=b.obj", OCTET, 400, "more than once"),
        (STOOL, "name=a.obj&segment=magic", OCTET, 400, "segment must be one of"),
        (STOOL, "name=a.obj&split=maybe", OCTET, 400, "split must be 1 or 0"),
        (STOOL, "name=a.obj&fit=-1", OCTET, 400, "fit must be 0"),
        (STOOL, "name=a.obj&fit=nan", OCTET, 400, "fit must be 0"),
        (STOOL, f"name=a.obj&fit={MAX_FIT_SECONDS + 1:g}", OCTET, 400, "fit must be 0"),
        (STOOL, "name=a.obj&fit=soon", OCTET, 400, "number of seconds"),
        (b"", "name=a.obj", OCTET, 400, "is empty"),
        (b"this is not\nan obj file\n", "name=a.obj&fit=0", OCTET, 400, "a.obj"),
        (b"v 0 0 0\nv 1 0 0\n", "name=a.obj&fit=0", OCTET, 400, "no parts"),
        (b"glTF garbage", "name=a.glb&fit=0", OCTET, 400, "a.glb: unreadable mesh file"),
        (STOOL, "name=a.obj", "application/json", 415, "application/octet-stream"),
    ],
)
def test_bad_imports_are_4xx_json_and_change_nothing(app, state, tmp_path, data, query, content_type, status, message):
    before = (state.version, state.shape, state.session_path, sorted(tmp_path.iterdir()))
    reply = upload(app, data, query, content_type)
    assert reply.status == status, reply.json()
    assert message in reply.json()["error"]
    assert "splice-import-" not in reply.json()["error"]  # never the temporary copy's path
    assert (state.version, state.shape, state.session_path, sorted(tmp_path.iterdir())) == before


def test_an_oversize_file_is_413(state):
    app = EditorApp(state, importer=MeshImporter(lambda: tiny_model(), max_bytes=1000))
    reply = upload(app, STOOL, "name=stool.obj")
    assert reply.status == 413 and reply.json()["kind"] == "PayloadTooLargeError"
    assert "over the limit of 1000 bytes" in reply.json()["error"]
    assert app.snapshot()["import"]["max_bytes"] == 1000


def test_without_a_network_the_import_is_409_and_the_page_is_told(state):
    off = EditorApp(state)
    assert off.snapshot()["import"] == {"available": False}
    reply = upload(off, STOOL, "name=stool.obj")
    assert reply.status == 409 and reply.json()["kind"] == "ImportUnavailableError"

    def no_checkpoint():
        raise InvalidValueError("no checkpoint in /nowhere")

    reply = upload(EditorApp(state, importer=MeshImporter(no_checkpoint)), STOOL, "name=stool.obj")
    assert reply.status == 409 and "no checkpoint in /nowhere" in reply.json()["error"]


def test_one_import_at_a_time(state):
    started, release = threading.Event(), threading.Event()

    def slow_model():
        started.set()
        release.wait(10)
        return tiny_model()

    app = EditorApp(state, importer=MeshImporter(slow_model))
    replies = []
    first = threading.Thread(target=lambda: replies.append(upload(app, STOOL, "name=a.obj&fit=0")))
    first.start()
    try:
        assert started.wait(10)
        busy = upload(app, STOOL, "name=b.obj&fit=0")
        assert busy.status == 409 and busy.json()["kind"] == "ImportBusyError"
    finally:
        release.set()
        first.join(10)
    assert replies[0].status == 200 and replies[0].json()["imported"]["file"] == "a.obj"


def test_the_default_budget_is_the_cli_s_and_fitconfig_s(app):
    assert FitConfig().seconds == DEFAULT_FIT_SECONDS
    parser = argparse.ArgumentParser()
    cmd_mesh.register(parser.add_subparsers())
    assert parser.parse_args(["import", "a.obj", "--out", "a.shape.npz"]).fit == DEFAULT_FIT_SECONDS
    assert app.snapshot()["import"]["fit_seconds"] == DEFAULT_FIT_SECONDS
    assert parse_import_query("name=a.obj", DEFAULT_FIT_SECONDS).fit_seconds == DEFAULT_FIT_SECONDS
    assert parse_import_query("name=a.obj&fit=0", DEFAULT_FIT_SECONDS).fit_seconds is None
    assert parse_import_query("name=C%3A%5Cmeshes%5CChair.OBJ", 1.0).suffix == ".obj"


# --- over HTTP: the import's own body limit ---------------------------------------------


def _post(server, path, data, content_type, query="", declare_only=False):
    """(status, JSON reply) of one POST of ``data``; ``declare_only``: send its Content-Length but not
    the body (a server that refuses the length answers at once; nothing is left unread to reset)."""
    target = f"{path}?{query}" if query else path
    head = (
        f"POST {target} HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\nX-Splice-Token: {server.token}\r\n"
        f"Content-Type: {content_type}\r\nContent-Length: {len(data)}\r\nConnection: close\r\n\r\n"
    ).encode()
    with socket.create_connection(("127.0.0.1", server.port), timeout=30) as sock:
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            sock.sendall(head if declare_only else head + data)
        response = http.client.HTTPResponse(sock)
        response.begin()
        return response.status, json.loads(response.read())


def test_an_upload_over_the_general_body_limit_passes_only_on_the_import_route(state, importer):
    # Comment lines pad a valid OBJ past the 1 MiB of every other route.
    padded = STOOL + b"# padding\n" * 150_000
    assert 1 << 20 < len(padded) < 2 << 20
    limits = ServerLimits(max_import_bytes=2 << 20)
    with EditorServer(EditorApp(state, importer=importer), port=0, limits=limits) as server:
        status, reply = _post(server, "/api/import", padded, OCTET, "name=stool.obj&fit=0")
        assert status == 200 and reply["imported"]["parts"] == 2
        status, reply = _post(server, "/api/select", padded, "application/json", declare_only=True)
        assert status == 413 and reply["kind"] == "PayloadTooLarge" and "1 MiB" in reply["error"]
        oversize = padded + b"#" * (1 << 20)
        status, reply = _post(server, "/api/import", oversize, OCTET, "name=stool.obj&fit=0", declare_only=True)
        assert status == 413 and "2 MiB" in reply["error"]


def test_the_body_limit_lets_one_upload_in_at_a_time():
    """A second upload is refused before its body is read while the first is in progress."""
    inside, release = anyio.Event(), anyio.Event()
    sent: list[tuple[int, bytes]] = []

    async def app(scope, receive, send):
        await receive()
        inside.set()
        await release.wait()
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"{}"})

    limit = BodyLimit(app, max_bytes=10, timeout_s=5, uploads={"/api/import": 100})

    def request(path):
        scope = {"type": "http", "method": "POST", "path": path, "headers": [(b"content-length", b"50")]}

        async def receive():
            return {"type": "http.request", "body": b"x" * 50, "more_body": False}

        async def send(message):
            if message["type"] == "http.response.start":
                sent.append((path, message["status"]))

        return limit(scope, receive, send)

    async def main():
        async with anyio.create_task_group() as group:
            group.start_soon(request, "/api/import")
            await inside.wait()
            await request("/api/import")  # refused at once: 409
            await request("/api/select")  # another route: its own 10-byte limit
            release.set()
        await request("/api/import")  # the first has finished: accepted again (it returns at once now)

    anyio.run(main)
    assert sent == [("/api/import", 409), ("/api/select", 413), ("/api/import", 200), ("/api/import", 200)]
