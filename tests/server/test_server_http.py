"""The editor's HTTP surface against a real ``splice serve`` on 127.0.0.1: the token, the
Origin and Host checks, path confinement to the workspace, request framing and limits,
and 4xx JSON for every known bad payload.

One server process serves the module (it starts in about a second on the box proxy);
tests that need other limits (a short head deadline, a small connection cap) run an
:class:`EditorServer` on a thread. Every socket has a timeout, so nothing here can hang.
"""

import contextlib
import http.client
import json
import os
import re
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

from splice_apps.server import EditorApp, EditorServer, ServerLimits
from splice_core import save_shape
from splice_core.samples import geometric_chair
from splice_core.session_file import SESSION_FORMAT
from tests.server.serve_process import start_serve

TIMEOUT_S = 5.0
LIMITS = ServerLimits()
JSON = {"Content-Type": "application/json"}


class Served:
    """A running ``splice serve``: where it is, its token and workspace, and request helpers."""

    def __init__(self, port: int, token: str, workspace: Path, outside: Path) -> None:
        self.port, self.token, self.workspace, self.outside = port, token, workspace, outside

    def request(self, method, path, body=None, headers=None, token=True):
        """(status, headers, body bytes) of one request on a fresh connection."""
        all_headers = {**({"X-Splice-Token": self.token} if token else {}), **(headers or {})}
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=TIMEOUT_S)
        try:
            connection.request(method, path, body=body, headers=all_headers)
            response = connection.getresponse()
            return response.status, {k.lower(): v for k, v in response.getheaders()}, response.read()
        finally:
            connection.close()

    def post(self, path, body):
        raw = body if isinstance(body, bytes) else json.dumps(body).encode()
        status, _, data = self.request("POST", path, raw, JSON)
        return status, json.loads(data)

    def state(self):
        status, _, data = self.request("GET", "/api/state")
        assert status == 200
        return json.loads(data)

    def head(self, extra: str = "") -> bytes:
        """The Host and token header lines of a raw request."""
        return f"Host: 127.0.0.1:{self.port}\r\nX-Splice-Token: {self.token}\r\n{extra}".encode()


def exchange(port: int, data: bytes, timeout: float = TIMEOUT_S) -> tuple[bytes, bool]:
    """Send raw bytes on a new connection; (everything received, whether the server closed it)."""
    received = []
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            sock.sendall(data)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                chunk = sock.recv(65536)
            except TimeoutError:
                return b"".join(received), False
            except ConnectionResetError:
                return b"".join(received), True
            if not chunk:
                return b"".join(received), True
            received.append(chunk)
    return b"".join(received), False


def statuses(raw: bytes) -> list[int]:
    return [int(code) for code in re.findall(rb"(?:^|\r\n)HTTP/1\.1 (\d{3}) ", raw)]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    workspace = tmp_path_factory.mktemp("workspace")
    outside = tmp_path_factory.mktemp("outside")
    env = {
        **os.environ,
        "SPLICE_DISABLE_PLUGIN_AUTOLOAD": "1",
        "PYTHONUNBUFFERED": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
    }
    arguments = ["--port", "0", "--backend", "proxy", "--resolution", "16", "--no-diffusion",
                 "--workspace", str(workspace)]  # fmt: skip
    process, port, token = start_serve(arguments, env)
    try:
        yield Served(port, token, workspace, outside)
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.communicate(timeout=10)


@pytest.fixture
def edited(served):
    """The served session with at least one edit applied (so an undo would show)."""
    served.post("/api/select", {"part": 1})
    status, reply = served.post("/api/apply", {"op": "move", "params": {"parts": [1], "offset": [0, 0, 0.01]}})
    assert status == 200, reply
    return reply["state"]


# --- (a) the token -------------------------------------------------------------------


def test_the_api_needs_the_token_from_the_printed_url(served):
    status, headers, body = served.request("GET", "/api/state", token=False)
    assert status == 403 and "X-Splice-Token" in json.loads(body)["error"]
    assert served.request("GET", "/api/state", headers={"X-Splice-Token": "guess"}, token=False)[0] == 403
    assert served.request("GET", "/api/state", headers={"X-Splice-Token": served.token + "x"}, token=False)[0] == 403
    assert served.request("GET", f"/api/state?token={served.token}", token=False)[0] == 403  # the header, not the URL
    status, _, data = served.request("POST", "/api/undo", b"{}", JSON, token=False)
    assert status == 403 and json.loads(data)["error"]
    assert served.request("GET", "/api/state")[0] == 200
    assert served.request("GET", "/api/export.glb", token=False)[0] == 403
    status, headers, data = served.request("GET", "/api/export.glb")
    assert status == 200 and data[:4] == b"glTF" and headers["content-type"] == "model/gltf-binary"
    # The page itself is public; it reads the token from its own URL.
    status, _, page = served.request("GET", "/", token=False)
    assert status == 200 and served.token.encode() not in page


def test_every_response_has_the_security_headers(served):
    for path, token in (("/", False), ("/static/js/api.js", False), ("/api/state", True), ("/api/state", False)):
        _, headers, _ = served.request("GET", path, token=token)
        assert headers["x-content-type-options"] == "nosniff"
        assert headers["x-frame-options"] == "DENY"
        assert headers["referrer-policy"] == "no-referrer"
        assert headers["cache-control"] == "no-store"
        policy = headers["content-security-policy"]
        assert "default-src 'none'" in policy and "script-src 'self'" in policy and "frame-ancestors 'none'" in policy
        assert "unsafe" not in policy and "http" not in policy


# --- (b) Origin and Host -------------------------------------------------------------


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "http://127.0.0.1:1", "https://127.0.0.1:{port}"])
def test_a_foreign_origin_is_refused_even_with_the_token(served, origin):
    headers = {"Origin": origin.format(port=served.port), **JSON}
    status, _, data = served.request("POST", "/api/undo", b"{}", headers)
    assert status == 403 and json.loads(data)["error"]
    assert served.request("GET", "/api/state", headers={"Origin": origin.format(port=served.port)})[0] == 403


def test_the_servers_own_origin_and_loopback_host_pass(served):
    for origin in (f"http://127.0.0.1:{served.port}", f"http://localhost:{served.port}"):
        assert served.request("GET", "/api/state", headers={"Origin": origin})[0] == 200
    assert served.request("GET", "/api/state", headers={"Host": f"localhost:{served.port}"})[0] == 200
    assert served.request("GET", "/api/state", headers={"Host": "attacker.example"})[0] == 421


# --- (c) paths stay in the workspace --------------------------------------------------


def _entries(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


@pytest.mark.parametrize(
    ("route", "name"),
    [("/api/save", "x.session.npz"), ("/api/export", "x.glb")],
)
def test_save_and_export_outside_the_workspace_are_refused(served, route, name):
    link = served.workspace / "elsewhere"
    if not link.exists():
        link.symlink_to(served.outside, target_is_directory=True)
    file_link = served.workspace / f"link-{name}"
    if not file_link.is_symlink():
        file_link.symlink_to(served.outside / f"via-link-{name}")
    before_outside, before_parent = _entries(served.outside), _entries(served.workspace.parent)
    for path in (str(served.outside / name), f"../{name}", f"sub/../../{name}", f"elsewhere/{name}", file_link.name):
        status, reply = served.post(route, {"path": path})
        assert status == 403 and "outside the workspace" in reply["error"], (path, reply)
    assert _entries(served.outside) == before_outside and _entries(served.workspace.parent) == before_parent


def test_overwriting_a_file_of_another_kind_is_refused(served):
    for name, route in (("notes.session.npz", "/api/save"), ("notes.glb", "/api/export"), ("notes.obj", "/api/export")):
        victim = served.workspace / name
        victim.write_text("precious notes\n")
        status, reply = served.post(route, {"path": name})
        assert status == 409 and "not a" in reply["error"], reply
        assert victim.read_text() == "precious notes\n"
    (served.workspace / "folder.glb").mkdir(exist_ok=True)
    assert served.post("/api/export", {"path": "folder.glb"})[0] == 409
    assert (served.workspace / "folder.glb").is_dir()
    shape_file = save_shape(geometric_chair(), served.workspace / "a-shape.session.npz")
    before = shape_file.read_bytes()
    assert served.post("/api/save", {"path": shape_file.name})[0] == 409  # a shape file is not a session file
    assert shape_file.read_bytes() == before


def test_no_folder_is_created_and_suffixes_are_checked(served):
    for route, path in (("/api/save", "new-folder/x.session.npz"), ("/api/export", "new-folder/x.glb")):
        status, reply = served.post(route, {"path": path})
        assert status == 400 and "does not exist" in reply["error"]
        assert not (served.workspace / "new-folder").exists()
    for route, path in (("/api/save", "x.txt"), ("/api/save", "x.npz"), ("/api/export", "x.stl"), ("/api/export", "x")):
        status, reply = served.post(route, {"path": path})
        assert status == 400 and "must end in" in reply["error"], reply
        assert not (served.workspace / path).exists()


def test_saving_and_exporting_inside_the_workspace_work_and_overwrite_their_own_kind(served):
    from splice_core.file_format import peek_format

    (served.workspace / "out").mkdir(exist_ok=True)
    for _ in range(2):  # the second time over the first file
        status, reply = served.post("/api/save", {"path": "out/mine.session.npz"})
        assert status == 200 and Path(reply["saved"]) == (served.workspace / "out/mine.session.npz").resolve()
        assert peek_format(served.workspace / "out/mine.session.npz") == SESSION_FORMAT
        status, reply = served.post("/api/export", {"path": str(served.workspace / "out/mine.glb")})
        assert status == 200 and (served.workspace / "out/mine.glb").read_bytes()[:4] == b"glTF"
    assert served.post("/api/export", {"path": "out/mine.obj"})[0] == 200
    assert served.post("/api/export", {"path": "out/mine.obj"})[0] == 200
    assert served.post("/api/save", {})[0] == 200  # the default session path is in the workspace


def test_mix_sources_come_from_the_workspace_only(served):
    secret = save_shape(geometric_chair(), served.outside / "secret.shape.npz")
    names = {s["name"] for s in served.state()["sources"]}
    for spec in (str(secret), "../" + secret.parent.name + "/secret.shape.npz", "/etc/passwd", "/no/such/file.npz"):
        status, reply = served.post("/api/sources", {"spec": spec})
        assert status == 403 and "outside the workspace" in reply["error"], (spec, reply)
    assert {s["name"] for s in served.state()["sources"]} == names
    mine = save_shape(geometric_chair(), served.workspace / "mine.shape.npz")
    status, reply = served.post("/api/sources", {"spec": mine.name})
    assert status == 200 and reply["source"] == "mine"
    assert served.post("/api/sources", {"spec": "missing.shape.npz"})[0] == 400
    (served.workspace / "text.txt").write_text("x")
    assert served.post("/api/sources", {"spec": "text.txt"})[0] == 400
    assert served.post("/api/sources", {"spec": "sample:chair"})[0] == 200


# --- (d) framing and limits ----------------------------------------------------------


def test_an_oversized_body_is_refused_unread_and_not_run_as_the_next_request(served, edited):
    hidden = b"POST /api/undo HTTP/1.1\r\n" + served.head(
        "Content-Type: application/json\r\nContent-Length: 2\r\n\r\n{}"
    )
    request = (
        b"POST /api/select HTTP/1.1\r\n"
        + served.head(f"Content-Type: application/json\r\nContent-Length: {LIMITS.max_body_bytes + 1}\r\n\r\n")
        + hidden
    )
    started = time.monotonic()
    raw, closed = exchange(served.port, request)
    assert statuses(raw) == [413] and closed and time.monotonic() - started < TIMEOUT_S
    assert b'"error"' in raw
    after = served.state()
    assert after["history"]["cursor"] == edited["history"]["cursor"] and after["version"] == edited["version"]


def test_a_chunked_body_over_the_limit_is_refused(served, edited):
    chunk = b" " * 65536
    body = (b"%x\r\n" % len(chunk) + chunk + b"\r\n") * (LIMITS.max_body_bytes // len(chunk) + 1) + b"0\r\n\r\n"
    request = b"POST /api/undo HTTP/1.1\r\n" + served.head("Content-Type: application/json\r\n")
    request += b"Transfer-Encoding: chunked\r\n\r\n" + body
    raw, closed = exchange(served.port, request)
    assert statuses(raw) == [413] and closed
    assert served.state()["history"]["cursor"] == edited["history"]["cursor"]


@pytest.mark.parametrize("length", [b"-5", b"abc", b"1e3", b"5, 7"])
def test_a_malformed_content_length_is_a_quick_400(served, edited, length):
    request = b"POST /api/undo HTTP/1.1\r\n" + served.head("Content-Type: application/json\r\n")
    request += b"Content-Length: " + length + b"\r\n\r\n{}"
    started = time.monotonic()
    raw, closed = exchange(served.port, request)
    assert statuses(raw) == [400] and closed and time.monotonic() - started < 2.0
    assert served.state()["history"]["cursor"] == edited["history"]["cursor"]


def test_an_endless_request_head_is_cut_off(served):
    # Headers that never end: h11 stops buffering at max_head_bytes and uvicorn answers 400.
    request = b"GET /api/state HTTP/1.1\r\n" + served.head()
    request += b"".join(b"X-Padding-%d: %s\r\n" % (k, b"a" * 1000) for k in range(2 * LIMITS.max_head_bytes // 1000))
    raw, closed = exchange(served.port, request)
    assert statuses(raw) == [400] and closed


def test_idle_connections_beyond_the_cap_do_not_block_a_new_request(served):
    idle = []
    try:
        for _ in range(LIMITS.max_connections + 8):
            idle.append(socket.create_connection(("127.0.0.1", served.port), timeout=TIMEOUT_S))
        time.sleep(0.2)  # let the server accept them all
        raw, _ = exchange(served.port, b"GET /api/state HTTP/1.1\r\n" + served.head("Connection: close\r\n\r\n"))
        assert statuses(raw) in ([200], [503])
    finally:
        for sock in idle:
            sock.close()
    deadline = time.monotonic() + TIMEOUT_S
    while served.request("GET", "/api/state")[0] != 200:  # the slots come back once the sockets are gone
        assert time.monotonic() < deadline
        time.sleep(0.05)


@pytest.fixture
def small_server(make_state):
    """An EditorServer on a thread with tight limits: 4 connections, a 0.5 s head deadline."""
    limits = ServerLimits(max_connections=4, head_timeout_s=0.5, keep_alive_s=1)
    with EditorServer(EditorApp(make_state(resolution=16)), port=0, limits=limits) as server:
        yield server


def test_silent_and_slow_connections_are_closed_after_the_head_deadline(small_server):
    address = ("127.0.0.1", small_server.port)
    with socket.create_connection(address, TIMEOUT_S) as silent, socket.create_connection(address, TIMEOUT_S) as slow:
        slow.sendall(b"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # never finishes its head
        started = time.monotonic()
        assert silent.recv(100) == b"" and slow.recv(100) == b""
        assert 0.3 < time.monotonic() - started < 3.0


def test_beyond_the_connection_cap_a_request_gets_503(small_server):
    idle = []
    try:
        for _ in range(6):
            sock = socket.create_connection(("127.0.0.1", small_server.port), timeout=TIMEOUT_S)
            idle.append(sock)
        time.sleep(0.1)
        request = f"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Splice-Token: {small_server.token}\r\n\r\n"
        raw, closed = exchange(small_server.port, request.encode(), timeout=2.0)
        assert statuses(raw) == [503] and closed
    finally:
        for sock in idle:
            sock.close()
    time.sleep(0.6)  # past the head deadline: the server has dropped them too
    raw, _ = exchange(small_server.port, request.replace("\r\n\r\n", "\r\nConnection: close\r\n\r\n").encode())
    assert statuses(raw) == [200]


# --- (e) bad payloads are 4xx JSON, never 500 ---------------------------------------

BAD_PAYLOADS = [
    ("/api/select", b"{"),
    ("/api/select", b"[1]"),
    ("/api/select", b"\xff\xfe"),
    ("/api/select", b"[" * 100_000),
    ("/api/select", b'{"part": NaN}'),
    ("/api/select", b'{"part": 1' + b"0" * 5000 + b"}"),
    ("/api/select", {"face": 0, "version": [1]}),
    ("/api/select", {"face": 0, "version": "1"}),
    ("/api/select", {"face": -1}),
    ("/api/select", {"part": -1}),
    ("/api/select", {"part": 99}),
    ("/api/select", {"part": 2**70}),
    ("/api/select", {"part": "1"}),
    ("/api/copy", {"offset": 5}),
    ("/api/copy", {"offset": [None, 0, 0]}),
    ("/api/copy", {"offset": [1, 2]}),
    ("/api/copy", {"offset": [10**400, 0, 0]}),
    ("/api/transform", {"mode": "translate", "part": 1, "delta": [1]}),
    ("/api/transform", {"mode": "warp", "part": 1, "delta": {}}),
    ("/api/transform", {"mode": "translate", "part": 99, "delta": {"offset": [0, 0, 0.1]}}),
    ("/api/apply", {"op": "explode"}),
    ("/api/apply", {"op": ["move"]}),
    ("/api/apply", {"op": "move", "params": [1]}),
    ("/api/apply", {"op": "move", "params": {"parts": 0, "offset": 5}}),
    ("/api/apply", {"op": "move", "params": {"parts": 99, "offset": [0, 0, 1]}}),
    ("/api/apply", {"op": "move", "params": {"parts": 0, "offset": [0, 0, 1]}, "raw": "yes"}),
    ("/api/apply", {"op": "refine", "params": {}}),
    ("/api/mix", {"source": "original", "take": {"a": 1}}),
    ("/api/mix", {"source": "original", "take": [None]}),
    ("/api/mix", {"source": "original", "take": 0, "replace_selected": "yes"}),
    ("/api/mix", {"source": ["original"], "take": 0}),
    ("/api/sources", {"spec": 5}),
    ("/api/sources", {"spec": "sample:nope"}),
    ("/api/goto", {"cursor": -1}),
    ("/api/goto", {"cursor": 10**6}),
    ("/api/goto", {"cursor": [0]}),
    ("/api/save", {"path": 5}),
    ("/api/save", {"path": "bad\x00name.session.npz"}),
    ("/api/export", {"path": ["x.glb"]}),
    ("/api/teleport", {}),
]


@pytest.mark.parametrize(("route", "body"), BAD_PAYLOADS, ids=[f"{r}-{i}" for i, (r, _) in enumerate(BAD_PAYLOADS)])
def test_known_bad_payloads_get_a_4xx_json_error_and_change_nothing(served, route, body):
    before = served.state()
    status, reply = served.post(route, body)
    assert 400 <= status < 500 and isinstance(reply["error"], str) and reply["error"], (status, reply)
    after = served.state()
    assert (after["version"], after["history"]) == (before["version"], before["history"])


def test_wrong_method_and_content_type_are_4xx_json(served):
    status, _, data = served.request("DELETE", "/api/state")
    assert status == 405 and json.loads(data)["error"]
    status, _, data = served.request("POST", "/api/undo", b"{}", {"Content-Type": "text/plain"})
    assert status == 415 and json.loads(data)["error"]


def test_the_workspace_option_keeps_the_default_session_inside(tmp_path):
    from splice_apps.cli.cmd_serve import choose_workspace
    from splice_core import InvalidValueError

    workspace, session = choose_workspace(tmp_path, Path("chair.session.npz"), explicit_session=False)
    assert workspace.root == tmp_path.resolve() and session == tmp_path.resolve() / "chair.session.npz"
    with pytest.raises(InvalidValueError, match="outside --workspace"):
        choose_workspace(tmp_path, Path("/elsewhere/s.session.npz"), explicit_session=True)
    with pytest.raises(InvalidValueError, match="not an existing folder"):
        choose_workspace(tmp_path / "missing", Path("s.session.npz"), explicit_session=False)
    workspace, session = choose_workspace(None, tmp_path / "s.session.npz", explicit_session=True)
    assert workspace.root == tmp_path.resolve() and session == tmp_path / "s.session.npz"
