"""Serve an :class:`~splice_apps.server.app.EditorApp` with uvicorn (h11) and Starlette.

Bound to 127.0.0.1 by default. The HTTP protocol itself (framing, keep-alive, the
connection cap, the header-size cap) is uvicorn's, configured from
:class:`~splice_apps.server.limits.ServerLimits`; what is the editor's own is in
:mod:`.asgi`: the Host, Origin and token checks, the body limit, security headers and
JSON errors. The token is made per run (``secrets.token_urlsafe``) and is part of
:attr:`EditorServer.url`; only someone who has that URL can use the API.
"""

from __future__ import annotations

import secrets
import socket
import threading
import time

import uvicorn

from splice_apps.server.app import EditorApp
from splice_apps.server.asgi import build_asgi_app
from splice_apps.server.guard import is_loopback, own_origins
from splice_apps.server.limits import ServerLimits
from splice_apps.server.protocol import head_timeout_protocol

__all__ = ["EditorServer", "is_loopback"]

#: How long :meth:`EditorServer.start` waits for the server to accept connections.
START_TIMEOUT_S = 30.0


def _listening_socket(host: str, port: int, backlog: int) -> socket.socket:
    # Bound here rather than by uvicorn so the port (port 0 picks one) is known before
    # serving starts, e.g. to print the URL.
    family, kind, proto, _, address = socket.getaddrinfo(
        host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
    )[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(backlog)
    except OSError:
        sock.close()
        raise
    return sock


class EditorServer:
    """An HTTP server for one editing session.

    Args:
        app: what answers the requests.
        host: address to bind (default loopback only).
        port: port to bind; 0 picks a free one (see :attr:`port`).
        token: the API token (default: a fresh ``secrets.token_urlsafe(32)``).
        limits: body size, connection cap and timeouts.

    Use :meth:`serve_forever` in the foreground (Ctrl-C or SIGTERM stops it), or
    :meth:`start` / :meth:`stop` (or ``with EditorServer(...) as server:``) to run it on a
    background thread.
    """

    def __init__(
        self,
        app: EditorApp,
        host: str = "127.0.0.1",
        port: int = 8080,
        *,
        token: str | None = None,
        limits: ServerLimits | None = None,
    ) -> None:
        self.app = app
        self.host = host
        self.token = token or secrets.token_urlsafe(32)
        self.limits = limits or ServerLimits()
        self._socket = _listening_socket(host, int(port), self.limits.backlog)
        asgi = build_asgi_app(
            app,
            token=self.token,
            origins=own_origins(host, self.port),
            loopback_only=is_loopback(host),
            limits=self.limits,
        )
        config = uvicorn.Config(
            asgi,
            http=head_timeout_protocol(self.limits.head_timeout_s),
            ws="none",
            lifespan="off",
            loop="asyncio",
            log_config=None,  # leave the process's logging alone
            access_log=False,
            server_header=False,
            limit_concurrency=self.limits.max_connections,
            timeout_keep_alive=self.limits.keep_alive_s,
            h11_max_incomplete_event_size=self.limits.max_head_bytes,
            backlog=self.limits.backlog,
            timeout_graceful_shutdown=self.limits.shutdown_grace_s,
        )
        self._server = uvicorn.Server(config)
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port actually bound."""
        return int(self._socket.getsockname()[1])

    @property
    def base_url(self) -> str:
        """The server's address, without the token."""
        host = self.host
        if host in ("", "0.0.0.0", "::"):
            host = "127.0.0.1"
        if ":" in host:
            host = f"[{host}]"
        return f"http://{host}:{self.port}/"

    @property
    def url(self) -> str:
        """Where to point a browser: :attr:`base_url` with the token."""
        return f"{self.base_url}?token={self.token}"

    def serve_forever(self) -> None:
        """Serve in this thread until :meth:`stop` is called from another (or Ctrl-C / SIGTERM).

        In the main thread uvicorn handles SIGINT and SIGTERM, shuts down, and then
        re-raises the signal, so a ``KeyboardInterrupt`` handler around this still runs.
        """
        self._server.run(sockets=[self._socket])

    def start(self) -> EditorServer:
        """Serve on a background (daemon) thread; returns once connections are accepted."""
        if self._thread is not None:
            raise RuntimeError("server already started")
        self._thread = threading.Thread(target=self.serve_forever, name="splice-editor-server", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the editor server did not start")
            time.sleep(0.01)
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Stop serving and release the port."""
        self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        self._socket.close()

    def __enter__(self) -> EditorServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
