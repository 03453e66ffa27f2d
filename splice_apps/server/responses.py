"""JSON responses sent straight from ASGI middleware (before any route runs)."""

from __future__ import annotations

import json
from typing import Any

from starlette.types import Send


async def send_json(send: Send, status: int, data: Any, *, close: bool = False) -> None:
    """Send ``data`` as a complete JSON response; ``close`` ends the connection after it.

    Closing matters after refusing a request whose body was not read: nothing the client
    still sends on that connection is looked at.
    """
    body = json.dumps(data).encode("utf-8")
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    if close:
        headers.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
