"""The editor as an ASGI application: Starlette around :class:`~splice_apps.server.app.EditorApp`.

From the outside in: :class:`~.headers.SecurityHeaders` (every response, errors
included), Starlette's error handling (JSON bodies, 500 only for a bug), the
:class:`~.guard.RequestGuard` (Host, Origin, token), :class:`~.limits.BodyLimit`, and one
route that hands the request to :meth:`EditorApp.handle` on a worker thread: decoding
blocks for a while, and the event loop must keep accepting and refusing requests
meanwhile. :class:`~splice_apps.server.state.EditorState`'s lock serialises the edits.
"""

from __future__ import annotations

import logging

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.routing import Route
from starlette.types import ASGIApp

from splice_apps.server.app import EditorApp
from splice_apps.server.errors import error_body
from splice_apps.server.guard import RequestGuard
from splice_apps.server.headers import SecurityHeaders
from splice_apps.server.limits import UPLOAD_PATHS, BodyLimit, ServerLimits

_log = logging.getLogger(__name__)

#: Methods routed to the app (which answers 405 with JSON for all but GET and POST).
METHODS = ["GET", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"]


async def _http_error(request: Request, error: Exception) -> Response:
    assert isinstance(error, HTTPException)
    return JSONResponse(error_body(error.detail, type(error).__name__), error.status_code, headers=error.headers)


async def _server_error(request: Request, error: Exception) -> Response:
    _log.error("editor request %s %s failed", request.method, request.url.path, exc_info=error)
    return JSONResponse(error_body(error), 500)


def build_asgi_app(
    app: EditorApp,
    *,
    token: str,
    origins: frozenset[str],
    loopback_only: bool,
    limits: ServerLimits,
) -> ASGIApp:
    """The ASGI application serving ``app``.

    Args:
        app: what answers requests.
        token: the per-run token every ``/api`` request must carry.
        origins: the server's own origins (requests from any other are refused).
        loopback_only: apply the Host check (bound to a loopback address).
        limits: the body limits and body deadlines are taken from here.
    """

    async def endpoint(request: Request) -> Response:
        body = await request.body()
        reply = await run_in_threadpool(
            app.handle,
            request.method,
            request.scope["path"],
            body,
            request.headers.get("content-type", ""),
            request.scope["query_string"].decode("latin-1"),
        )
        return Response(
            reply.body, status_code=reply.status, headers=dict(reply.headers), media_type=reply.content_type
        )

    starlette = Starlette(
        routes=[Route("/{path:path}", endpoint, methods=METHODS)],
        middleware=[
            Middleware(RequestGuard, token=token, origins=origins, loopback_only=loopback_only),
            Middleware(
                BodyLimit,
                max_bytes=limits.max_body_bytes,
                timeout_s=limits.body_timeout_s,
                uploads=dict.fromkeys(UPLOAD_PATHS, limits.max_import_bytes),
                upload_timeout_s=limits.import_body_timeout_s,
            ),
        ],
        exception_handlers={HTTPException: _http_error, Exception: _server_error},
    )
    return SecurityHeaders(starlette)
