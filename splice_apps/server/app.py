"""The editor's HTTP API as plain functions: (method, path, body) -> :class:`Response`.

No sockets here: :mod:`splice_apps.server.server` feeds requests in, tests call
:meth:`EditorApp.handle` directly. Every ``POST`` takes and every ``/api`` route returns
JSON; a ``POST`` answers with the new state (``{"state": ...}``) so the page redraws
from one source of truth.

=======  ====================  ==================================================
method   path                  body -> effect
=======  ====================  ==================================================
GET      ``/``                 the page
GET      ``/static/...``       the page's scripts, styles and the bundled three.js
GET      ``/api/state``        the state (:meth:`EditorState.snapshot`)
GET      ``/api/mesh``         the current mesh (:func:`payload.mesh_payload`)
GET      ``/api/export.glb``   the current mesh as a GLB download
POST     ``/api/select``       ``{"part": i | null}`` or ``{"face": f, "version": v}``
POST     ``/api/transform``    ``{"mode", "part", "delta"}``: one gizmo drag, one edit
POST     ``/api/apply``        ``{"op", "params", "raw": bool}``: any registered op
POST     ``/api/copy``         ``{"offset"?}``: copy the selected part
POST     ``/api/delete``       delete the selected part
POST     ``/api/mix``          ``{"source", "take", "replace_selected"?, "fit"?}``
POST     ``/api/sources``      ``{"spec", "name"?}``: load a mix source
POST     ``/api/undo``         undo; ``/api/redo`` redo; ``/api/goto`` ``{"cursor"}``
POST     ``/api/save``         ``{"path"?}``: save the session
POST     ``/api/export``       ``{"path"?}``: write the mesh (``.glb .obj .ply``)
=======  ====================  ==================================================

Errors are ``{"error": message, "kind": exception class}`` with status 400 for bad
input (anything a :class:`~splice_core.SpliceError` or a file error reports) and 500
otherwise.
"""

from __future__ import annotations

import json
import logging
import mimetypes
from collections.abc import Callable
from pathlib import Path
from typing import Any

import attrs

from splice_apps.server.payload import mesh_payload
from splice_apps.server.state import EditorState
from splice_core.errors import SpliceError

#: The page and its assets.
STATIC_DIR = Path(__file__).resolve().parent / "static"

_log = logging.getLogger(__name__)

JSON_TYPE = "application/json"


@attrs.frozen
class Response:
    """An HTTP response: status, body bytes, content type and extra headers."""

    status: int
    body: bytes
    content_type: str = JSON_TYPE
    headers: tuple[tuple[str, str], ...] = ()

    def json(self) -> Any:
        """The body parsed as JSON (for tests)."""
        return json.loads(self.body)


def json_response(data: Any, status: int = 200) -> Response:
    """``data`` as a JSON response."""
    return Response(status=status, body=json.dumps(data).encode("utf-8"))


def error_response(error: BaseException, status: int) -> Response:
    return json_response({"error": str(error), "kind": type(error).__name__}, status=status)


class BadRequest(SpliceError):
    """The request itself is malformed (not JSON, wrong field types)."""


Handler = Callable[[dict[str, Any]], Any]


class EditorApp:
    """Routes requests to one :class:`EditorState`.

    Args:
        state: the editing session.
        static_dir: folder served under ``/static/`` (``index.html`` is ``/``).
    """

    def __init__(self, state: EditorState, static_dir: Path = STATIC_DIR) -> None:
        self.state = state
        self.static_dir = Path(static_dir).resolve()
        self._posts: dict[str, Handler] = {
            "/api/select": self._select,
            "/api/transform": self._transform,
            "/api/apply": self._apply,
            "/api/copy": self._copy,
            "/api/delete": lambda body: self.state.delete(),
            "/api/mix": self._mix,
            "/api/sources": self._add_source,
            "/api/undo": lambda body: self.state.undo(),
            "/api/redo": lambda body: self.state.redo(),
            "/api/goto": lambda body: self.state.goto(_field(body, "cursor", int)),
            "/api/save": lambda body: {"saved": str(self.state.save(_optional_text(body, "path")))},
            "/api/export": lambda body: {"exported": str(self.state.export(_optional_text(body, "path")))},
        }

    # --- dispatch --------------------------------------------------------------------

    def handle(self, method: str, path: str, body: bytes = b"", content_type: str = "") -> Response:
        """Answer one request (``path`` without the query string)."""
        try:
            if method == "GET":
                return self._get(path)
            if method == "POST":
                handler = self._posts.get(path)
                if handler is None:
                    return json_response({"error": f"no such endpoint: POST {path}"}, status=404)
                if content_type.split(";")[0].strip().lower() != JSON_TYPE:
                    return json_response({"error": f"POST needs Content-Type {JSON_TYPE}"}, status=415)
                extra = handler(_json_object(body))
                reply = {"state": self.state.snapshot()}
                if isinstance(extra, dict):
                    reply.update(extra)
                return json_response(reply)
            return json_response({"error": f"method {method} not allowed"}, status=405)
        except (SpliceError, OSError, ValueError) as error:
            return error_response(error, status=400)
        except Exception as error:  # an unexpected failure: report it, keep serving
            _log.exception("editor request %s %s failed", method, path)
            return error_response(error, status=500)

    def _get(self, path: str) -> Response:
        if path == "/api/state":
            return json_response(self.state.snapshot())
        if path == "/api/mesh":
            version, decoded = self.state.current_mesh()
            return json_response(mesh_payload(version, decoded))
        if path == "/api/export.glb":
            return Response(
                status=200,
                body=self.state.export_bytes(".glb"),
                content_type="model/gltf-binary",
                headers=(("Content-Disposition", 'attachment; filename="splice-shape.glb"'),),
            )
        if path in ("/", "/index.html"):
            return self._static("index.html")
        if path.startswith("/static/"):
            return self._static(path[len("/static/") :])
        return json_response({"error": f"not found: {path}"}, status=404)

    def _static(self, relative: str) -> Response:
        target = (self.static_dir / relative).resolve()
        if not target.is_relative_to(self.static_dir) or not target.is_file():
            return json_response({"error": f"not found: {relative}"}, status=404)
        content_type = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        if target.suffix in (".js", ".mjs"):
            content_type = "text/javascript"
        return Response(status=200, body=target.read_bytes(), content_type=content_type)

    # --- POST handlers ---------------------------------------------------------------

    def _select(self, body: dict[str, Any]) -> Any:
        if "face" in body:
            version = body.get("version")
            return self.state.select_face(_field(body, "face", int), None if version is None else int(version))
        if "part" not in body:
            raise BadRequest("select: give 'part' (an index or null) or 'face'")
        return self.state.select(None if body["part"] is None else _field(body, "part", int))

    def _transform(self, body: dict[str, Any]) -> Any:
        delta = _field(body, "delta", dict)
        return {"applied": self.state.transform(_field(body, "mode", str), _field(body, "part", int), delta)}

    def _apply(self, body: dict[str, Any]) -> Any:
        params = body.get("params") or {}
        if not isinstance(params, dict):
            raise BadRequest("apply: 'params' must be an object")
        self.state.apply(_field(body, "op", str), params, raw=bool(body.get("raw", False)))

    def _copy(self, body: dict[str, Any]) -> Any:
        offset = body.get("offset")
        return self.state.copy() if offset is None else self.state.copy(tuple(offset))

    def _mix(self, body: dict[str, Any]) -> Any:
        take = body.get("take")
        if take is None or take == "":
            raise BadRequest("mix: say which parts of the source to take ('take')")
        return self.state.mix(
            _field(body, "source", str),
            take,
            replace_selected=bool(body.get("replace_selected", False)),
            fit=str(body.get("fit", "auto")),
        )

    def _add_source(self, body: dict[str, Any]) -> Any:
        return {"source": self.state.add_source(_field(body, "spec", str), _optional_text(body, "name"))}


def _json_object(body: bytes) -> dict[str, Any]:
    if not body.strip():
        return {}
    try:
        data = json.loads(body)
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise BadRequest(f"request body is not JSON: {error}") from error
    if not isinstance(data, dict):
        raise BadRequest("request body must be a JSON object")
    return data


def _field(body: dict[str, Any], name: str, kind: type) -> Any:
    if name not in body:
        raise BadRequest(f"missing field {name!r}")
    value = body[name]
    if kind is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise BadRequest(f"field {name!r} must be {kind.__name__}, got {type(value).__name__}")
    return value


def _optional_text(body: dict[str, Any], name: str) -> str | None:
    value = body.get(name)
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    if not isinstance(value, str):
        raise BadRequest(f"field {name!r} must be text")
    return value.strip()
