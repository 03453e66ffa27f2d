"""Serve an :class:`~splice_apps.server.app.EditorApp` over HTTP with the standard library.

Bound to 127.0.0.1 by default. The editor can read and write files wherever the user
running it can (save, export, load a mix source), so it is meant for the local machine:
on a loopback address it also refuses requests whose ``Host`` header names another
host (DNS rebinding), and every ``POST`` must be JSON, which a cross-site form cannot send.
"""

from __future__ import annotations

import ipaddress
import logging
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import urlsplit

from splice_apps.server.app import EditorApp, Response, json_response

_log = logging.getLogger(__name__)

#: Largest request body accepted (bytes).
MAX_BODY = 1 << 20
LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine only."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class _Handler(BaseHTTPRequestHandler):
    server: _EditorHTTPServer
    protocol_version = "HTTP/1.1"

    def do_GET(self) -> None:  # noqa: N802 (the standard library's naming)
        self._answer("GET")

    def do_POST(self) -> None:  # noqa: N802
        self._answer("POST")

    def _answer(self, method: str) -> None:
        if not self._host_allowed():
            self._send(json_response({"error": "unexpected Host header"}, status=421))
            return
        length = int(self.headers.get("Content-Length") or 0)
        if length > MAX_BODY:
            self._send(json_response({"error": f"request body over {MAX_BODY} bytes"}, status=413))
            return
        body = self.rfile.read(length) if length else b""
        path = urlsplit(self.path).path
        self._send(self.server.app.handle(method, path, body, self.headers.get("Content-Type", "")))

    def _host_allowed(self) -> bool:
        if not self.server.loopback_only:
            return True
        host = self.headers.get("Host", "")
        name = urlsplit(f"//{host}").hostname or ""
        return is_loopback(name)

    def _send(self, response: Response) -> None:
        self.send_response(response.status)
        self.send_header("Content-Type", response.content_type)
        self.send_header("Content-Length", str(len(response.body)))
        self.send_header("Cache-Control", "no-store")
        for name, value in response.headers:
            self.send_header(name, value)
        self.end_headers()
        self.wfile.write(response.body)

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (the standard library's signature)
        _log.debug("%s " + format, self.address_string(), *args)


class _EditorHTTPServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, address: tuple[str, int], app: EditorApp, loopback_only: bool) -> None:
        super().__init__(address, _Handler)
        self.app = app
        self.loopback_only = loopback_only


class EditorServer:
    """An HTTP server for one editing session.

    Args:
        app: what answers the requests.
        host: address to bind (default loopback only).
        port: port to bind; 0 picks a free one (see :attr:`port`).

    Use :meth:`serve_forever` in the foreground, or :meth:`start` / :meth:`stop` (or
    ``with EditorServer(...) as server:``) to run it on a background thread.
    """

    def __init__(self, app: EditorApp, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.app = app
        self.host = host
        self._httpd = _EditorHTTPServer((host, int(port)), app, loopback_only=is_loopback(host))
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port actually bound."""
        return int(self._httpd.server_address[1])

    @property
    def url(self) -> str:
        """Where to point a browser."""
        host = self.host
        if host in ("", "0.0.0.0", "::"):
            host = "127.0.0.1"
        if ":" in host:
            host = f"[{host}]"
        return f"http://{host}:{self.port}/"

    def serve_forever(self) -> None:
        """Serve until :meth:`stop` is called from another thread (or KeyboardInterrupt)."""
        try:
            self._httpd.serve_forever(poll_interval=0.2)
        finally:
            self._httpd.server_close()

    def start(self) -> EditorServer:
        """Serve on a background (daemon) thread; returns self."""
        if self._thread is not None:
            raise RuntimeError("server already started")
        self._thread = threading.Thread(target=self._httpd.serve_forever, kwargs={"poll_interval": 0.1}, daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Stop serving and release the port."""
        if self._thread is not None:
            self._httpd.shutdown()
            self._thread.join(timeout)
            self._thread = None
        self._httpd.server_close()

    def __enter__(self) -> EditorServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
