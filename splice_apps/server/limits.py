"""The server's resource limits, and the request-body limit the ASGI stack enforces.

uvicorn (with h11) owns the framing: it rejects a negative or non-numeric
``Content-Length`` with a 400, frames every body by its length or its chunks (an unread
body is never parsed as the next request), caps the request head, the number of
connections (503 beyond it) and idle keep-alive time. :class:`BodyLimit` adds the body
cap and a deadline for receiving the body; :mod:`.protocol` adds a deadline for the
request head. Worst-case request memory is about
``max_connections * (max_head_bytes + max_body_bytes)``: 32 MiB with the defaults.
"""

from __future__ import annotations

import anyio
import attrs
from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from splice_apps.server.errors import error_body
from splice_apps.server.responses import send_json


@attrs.frozen
class ServerLimits:
    """How much one client may ask of the server.

    Attributes:
        max_body_bytes: largest request body (413 beyond, answered from
            ``Content-Length`` before reading, or once a chunked body passes it).
        max_connections: open connections (and requests in progress) before new
            requests get a 503 (uvicorn's ``limit_concurrency``).
        keep_alive_s: an idle keep-alive connection is closed after this (uvicorn's
            ``timeout_keep_alive``).
        head_timeout_s: a connection must deliver a whole request head within this
            of opening, or of the previous response; else it is closed.
        body_timeout_s: the whole body must arrive within this of the head (408 otherwise).
        max_head_bytes: largest request line plus headers (h11's
            ``max_incomplete_event_size``; 400 beyond).
        backlog: connections the kernel queues before they are accepted.
        shutdown_grace_s: on stop, requests in progress get this long to finish.
    """

    max_body_bytes: int = 1 << 20
    max_connections: int = 32
    keep_alive_s: int = 5
    head_timeout_s: float = 10.0
    body_timeout_s: float = 10.0
    max_head_bytes: int = 16 * 1024
    backlog: int = 64
    shutdown_grace_s: int = 2


def _content_length(scope: Scope) -> int | None:
    """The declared body length; -1 when it is not a number (h11 lets no such request through)."""
    for name, value in scope["headers"]:
        if name == b"content-length":
            return int(value) if value.isdigit() else -1
    return None


class BodyLimit:
    """ASGI middleware: refuse request bodies over ``max_bytes`` and bodies that arrive too slowly.

    A declared ``Content-Length`` over the limit is answered 413 without reading a byte
    of the body; a chunked body is counted as it is read, and the read that passes the
    limit raises a 413. Both close the connection, so nothing the client still sends is
    read at all.
    """

    def __init__(self, app: ASGIApp, max_bytes: int, timeout_s: float) -> None:
        self.app = app
        self.max_bytes = int(max_bytes)
        self.timeout_s = float(timeout_s)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = _content_length(scope)
        if length == -1:
            await send_json(send, 400, error_body("Content-Length is not a number", "BadRequest"), close=True)
            return
        if length is not None and length > self.max_bytes:
            await send_json(send, 413, error_body(self._too_large(), "PayloadTooLarge"), close=True)
            return
        received = 0
        complete = False
        deadline = anyio.current_time() + self.timeout_s

        async def limited_receive() -> Message:
            nonlocal received, complete
            if complete:  # after the body: whatever the app waits for (a disconnect) is not bounded here
                return await receive()
            try:
                with anyio.fail_after(max(0.0, deadline - anyio.current_time())):
                    message = await receive()
            except TimeoutError:
                raise HTTPException(
                    408, f"request body not received within {self.timeout_s:g} s", headers={"Connection": "close"}
                ) from None
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise HTTPException(413, self._too_large(), headers={"Connection": "close"})
                complete = not message.get("more_body", False)
            else:
                complete = True
            return message

        await self.app(scope, limited_receive, send)

    def _too_large(self) -> str:
        return f"request body over {self.max_bytes} bytes"
