"""The server's resource limits, and the request-body limit the ASGI stack enforces.

uvicorn (with h11) owns the framing: it rejects a negative or non-numeric
``Content-Length`` with a 400, frames every body by its length or its chunks (an unread
body is never parsed as the next request), caps the request head, the number of
connections (503 beyond it) and idle keep-alive time. :class:`BodyLimit` adds the body
cap and a deadline for receiving the body; :mod:`.protocol` adds a deadline for the
request head.

One route takes files: ``POST /api/import`` (:data:`UPLOAD_PATHS`) may send up to
``max_import_bytes`` (32 MiB: a detailed GLB or OBJ from a modelling tool; the 1 MiB
of every other route would refuse most of them) within ``import_body_timeout_s``, and
only one such request is in progress at a time (a second is answered 409 before its
body is read). Worst-case request memory is therefore about
``max_connections * (max_head_bytes + max_body_bytes) + max_import_bytes``: 64 MiB with
the defaults.
"""

from __future__ import annotations

from collections.abc import Mapping

import anyio
import attrs
from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from splice_apps.server.errors import error_body
from splice_apps.server.responses import send_json

#: Default cap on an uploaded mesh (``ServerLimits.max_import_bytes``).
IMPORT_BODY_BYTES = 32 << 20
#: The routes that take a file as their body.
UPLOAD_PATHS = frozenset({"/api/import"})


def describe_bytes(count: int) -> str:
    """``count`` bytes for a message: ``32 MiB``, ``1 MiB``, ``512 KiB``, ``100 bytes``."""
    for unit, size in (("MiB", 1 << 20), ("KiB", 1 << 10)):
        if count >= size and count % size == 0:
            return f"{count // size} {unit}"
    return f"{count} bytes"


@attrs.frozen
class ServerLimits:
    """How much one client may ask of the server.

    Attributes:
        max_body_bytes: largest request body (413 beyond, answered from
            ``Content-Length`` before reading, or once a chunked body passes it).
        max_import_bytes: largest body of an upload route (:data:`UPLOAD_PATHS`), the
            same way.
        import_body_timeout_s: an upload's body must arrive within this of the head.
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
    max_import_bytes: int = IMPORT_BODY_BYTES
    import_body_timeout_s: float = 60.0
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

    Routes in ``uploads`` (path -> byte limit) get their own limit and
    ``upload_timeout_s``, one request at a time over all of them: while one is in
    progress (body and answer), another is answered 409 unread, so concurrent uploads
    cannot add up. The count lives on the event loop, which runs this middleware alone.
    """

    def __init__(
        self,
        app: ASGIApp,
        max_bytes: int,
        timeout_s: float,
        uploads: Mapping[str, int] | None = None,
        upload_timeout_s: float | None = None,
    ) -> None:
        self.app = app
        self.max_bytes = int(max_bytes)
        self.timeout_s = float(timeout_s)
        self.uploads = {path: int(limit) for path, limit in (uploads or {}).items()}
        self.upload_timeout_s = self.timeout_s if upload_timeout_s is None else float(upload_timeout_s)
        self._uploading = False

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        upload_limit = self.uploads.get(scope["path"]) if scope["method"] == "POST" else None
        if upload_limit is None:
            await self._limited(scope, receive, send, self.max_bytes, self.timeout_s)
            return
        if self._uploading:
            message = "another import is in progress; wait for it to finish"
            await send_json(send, 409, error_body(message, "ImportBusyError"), close=True)
            return
        self._uploading = True
        try:
            await self._limited(scope, receive, send, upload_limit, self.upload_timeout_s)
        finally:
            self._uploading = False

    async def _limited(self, scope: Scope, receive: Receive, send: Send, max_bytes: int, timeout_s: float) -> None:
        length = _content_length(scope)
        if length == -1:
            await send_json(send, 400, error_body("Content-Length is not a number", "BadRequest"), close=True)
            return
        if length is not None and length > max_bytes:
            await send_json(send, 413, error_body(_too_large(max_bytes), "PayloadTooLarge"), close=True)
            return
        received = 0
        complete = False
        deadline = anyio.current_time() + timeout_s

        async def limited_receive() -> Message:
            nonlocal received, complete
            if complete:  # after the body: whatever the app waits for (a disconnect) is not bounded here
                return await receive()
            try:
                with anyio.fail_after(max(0.0, deadline - anyio.current_time())):
                    message = await receive()
            except TimeoutError:
                raise HTTPException(
                    408, f"request body not received within {timeout_s:g} s", headers={"Connection": "close"}
                ) from None
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > max_bytes:
                    raise HTTPException(413, _too_large(max_bytes), headers={"Connection": "close"})
                complete = not message.get("more_body", False)
            else:
                complete = True
            return message

        await self.app(scope, limited_receive, send)


def _too_large(max_bytes: int) -> str:
    return f"request body over {max_bytes} bytes ({describe_bytes(max_bytes)})"
