"""Who may talk to the editor: the Host check, the Origin check and the per-run token.

The editor saves, exports and loads files as the user running it, so a request must
come from the page this server handed out:

* on a loopback address, the ``Host`` header must name this machine (421 otherwise),
  which defeats DNS rebinding;
* a request carrying an ``Origin`` header must come from the server's own origin
  (``http://127.0.0.1:PORT``, ``http://localhost:PORT``; 403 otherwise), so another
  site open in the same browser cannot drive the API;
* every ``/api`` request must carry the per-run token (printed in the URL the server
  prints, sent by the page as the ``X-Splice-Token`` header; 403 otherwise), so another
  local user or process that cannot read that URL cannot either.
"""

from __future__ import annotations

import hmac
import ipaddress
from collections.abc import Iterable
from urllib.parse import urlsplit

from starlette.types import ASGIApp, Receive, Scope, Send

from splice_apps.server.errors import error_body
from splice_apps.server.responses import send_json

#: The header the page sends the token in.
TOKEN_HEADER = "X-Splice-Token"
LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine only."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def host_name(host_header: str) -> str:
    """The name in a ``Host`` header (no port, no brackets); empty when it does not parse."""
    try:
        return urlsplit(f"//{host_header}").hostname or ""
    except ValueError:  # e.g. an unclosed IPv6 bracket
        return ""


def own_origins(host: str, port: int) -> frozenset[str]:
    """The origins a page served by this server has, bound to ``host`` on ``port``."""
    names = {"127.0.0.1", "localhost", "[::1]"}
    if host not in ("", "0.0.0.0", "::"):
        names.add(f"[{host}]" if ":" in host else host)
    return frozenset(f"http://{name}:{port}" for name in names)


def token_matches(given: Iterable[bytes], expected: str) -> bool:
    """Whether exactly one token was given and it is ``expected`` (compared in constant time)."""
    values = list(given)
    return len(values) == 1 and hmac.compare_digest(values[0], expected.encode("ascii"))


def _values(scope: Scope, name: bytes) -> list[bytes]:
    return [value for key, value in scope["headers"] if key == name]


class RequestGuard:
    """ASGI middleware applying the Host, Origin and token checks (see the module docstring).

    Args:
        app: what answers requests that pass.
        token: the per-run token (``secrets.token_urlsafe``).
        origins: the server's own origins (:func:`own_origins`).
        loopback_only: whether to apply the Host check (the server is bound to loopback).
    """

    def __init__(self, app: ASGIApp, *, token: str, origins: frozenset[str], loopback_only: bool) -> None:
        self.app = app
        self.token = token
        self.origins = origins
        self.loopback_only = loopback_only

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        refusal = self._refusal(scope)
        if refusal is not None:
            status, message = refusal
            await send_json(send, status, error_body(message, "Forbidden" if status == 403 else "MisdirectedRequest"))
            return
        await self.app(scope, receive, send)

    def _refusal(self, scope: Scope) -> tuple[int, str] | None:
        if self.loopback_only:
            hosts = _values(scope, b"host")
            name = host_name(hosts[0].decode("latin-1")) if len(hosts) == 1 else ""
            if not is_loopback(name):
                return 421, "unexpected Host header"
        origins = _values(scope, b"origin")
        if origins and (len(origins) > 1 or origins[0].decode("latin-1") not in self.origins):
            return 403, "request from a foreign origin"
        path = scope["path"]
        if (path == "/api" or path.startswith("/api/")) and not token_matches(
            _values(scope, TOKEN_HEADER.lower().encode()), self.token
        ):
            return 403, f"missing or wrong {TOKEN_HEADER} header: open the URL `splice serve` printed"
        return None
