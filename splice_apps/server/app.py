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
GET      ``/api/mesh``         the current mesh (:func:`payload.mesh_payload`);
                               ``?quality=preview``: the faster decoder's while the
                               main one has not decoded the shape yet
GET      ``/api/attention/P``  attention to part P at the current mesh's vertices
                               (:func:`payload.attention_payload`)
GET      ``/api/export.glb``   the current mesh as a GLB download
POST     ``/api/select``       ``{"part": i | null}`` or ``{"face": f, "version": v,
                               "quality"?}`` (the quality of the mesh clicked)
POST     ``/api/transform``    ``{"mode", "part", "delta"}``: one gizmo drag, one edit
POST     ``/api/apply``        ``{"op", "params", "raw": bool}``: any registered op
POST     ``/api/copy``         ``{"offset"?}``: copy the selected part
POST     ``/api/delete``       delete the selected part
POST     ``/api/mix``          ``{"source", "take", "replace_selected"?, "fit"?}``
POST     ``/api/interpolate``  ``{"source", "t", "pose"?, "towards"?, "replace"?}``: the
                               selected part towards a source's part (the slider)
POST     ``/api/sources``      ``{"spec", "name"?}``: load a mix source
POST     ``/api/undo``         undo; ``/api/redo`` redo; ``/api/goto`` ``{"cursor"}``
POST     ``/api/save``         ``{"path"?}``: save the session
POST     ``/api/export``       ``{"path"?}``: write the mesh (``.glb .obj .ply``)
POST     ``/api/import``       the bytes of a ``.glb``/``.obj``/``.ply`` file
                               (``application/octet-stream``; name and options in
                               the query, :mod:`.import_request`): encode and fit
                               it, and open it as a new session saved beside the
                               current one
=======  ====================  ==================================================

Paths in ``/api/save``, ``/api/export`` and ``/api/sources`` are relative to the
:class:`~splice_apps.server.workspace.Workspace` (default: the session file's folder)
and must stay inside it. An import takes no path: the file comes in the request body
(up to 32 MiB, :class:`~splice_apps.server.limits.ServerLimits`), and the new session
gets a name no file in the workspace has yet. Errors are ``{"error": message, "kind": exception class}``
with the status :func:`~splice_apps.server.errors.status_for` gives: a 4xx for anything
a request can cause, 500 only for an unexpected failure.
"""

from __future__ import annotations

import json
import logging
import mimetypes
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

import attrs

from splice_apps.server import fields
from splice_apps.server.decode_tier import FINAL, QUALITIES
from splice_apps.server.errors import BadRequest, ImportUnavailableError, error_body, status_for
from splice_apps.server.import_request import parse_import_query
from splice_apps.server.mesh_import import MeshImporter
from splice_apps.server.mix_sources import SAMPLE_PREFIX
from splice_apps.server.payload import attention_payload, mesh_payload
from splice_apps.server.state import EditorState
from splice_apps.server.workspace import Workspace
from splice_core.samples import BUNDLED

__all__ = ["JSON_TYPE", "STATIC_DIR", "BadRequest", "EditorApp", "Response", "error_response", "json_response"]

#: The page and its assets.
STATIC_DIR = Path(__file__).resolve().parent / "static"

_log = logging.getLogger(__name__)

JSON_TYPE = "application/json"
#: Content type of a request whose body is a file (``POST /api/import``).
UPLOAD_TYPE = "application/octet-stream"
#: ``GET /api/attention/<part index>``.
ATTENTION_PREFIX = "/api/attention/"


def _path_index(text: str, what: str) -> int:
    """A part index written in a path (digits only)."""
    if not text.isdigit() or not text.isascii() or len(text) > 6:
        raise BadRequest(f"{what}: the path must end in a part index, got {text!r}"[:200])
    return int(text)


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


def mesh_quality(query: str) -> str:
    """The ``quality`` asked for in a ``GET /api/mesh`` query string (default ``final``)."""
    values = parse_qs(query).get("quality", [FINAL])
    if len(values) != 1 or values[0] not in QUALITIES:
        raise BadRequest(f"mesh: quality must be one of {', '.join(QUALITIES)}, got {', '.join(values)!r}")
    return values[0]


def json_response(data: Any, status: int = 200) -> Response:
    """``data`` as a JSON response."""
    return Response(status=status, body=json.dumps(data).encode("utf-8"))


def error_response(error: BaseException, status: int) -> Response:
    """``error`` as a JSON error response with ``status``."""
    return json_response(error_body(error), status=status)


def _media_type(content_type: str) -> str:
    return content_type.split(";")[0].strip().lower()


Handler = Callable[[dict[str, Any]], Any]
#: A route whose body is a file: (body bytes, query string) -> extra reply fields.
UploadHandler = Callable[[bytes, str], Any]


class EditorApp:
    """Routes requests to one :class:`EditorState`.

    Args:
        state: the editing session.
        static_dir: folder served under ``/static/`` (``index.html`` is ``/``).
        workspace: the folder save, export and mix sources are confined to (default:
            the folder of the state's session file).
        importer: encodes uploaded meshes for ``POST /api/import`` (None: the route
            answers 409 and the page disables its Import button).
    """

    def __init__(
        self,
        state: EditorState,
        static_dir: Path = STATIC_DIR,
        workspace: Workspace | None = None,
        importer: MeshImporter | None = None,
    ) -> None:
        self.state = state
        self.static_dir = Path(static_dir).resolve()
        self.workspace = workspace if workspace is not None else Workspace(Path(state.session_path).resolve().parent)
        self.importer = importer
        self._uploads: dict[str, UploadHandler] = {"/api/import": self._import}
        self._posts: dict[str, Handler] = {
            "/api/select": self._select,
            "/api/transform": self._transform,
            "/api/apply": self._apply,
            "/api/copy": self._copy,
            "/api/delete": lambda body: self.state.delete(),
            "/api/mix": self._mix,
            "/api/interpolate": self._interpolate,
            "/api/sources": self._add_source,
            "/api/undo": lambda body: self.state.undo(),
            "/api/redo": lambda body: self.state.redo(),
            "/api/goto": lambda body: self.state.goto(fields.index(body, "cursor")),
            "/api/save": self._save,
            "/api/export": self._export,
        }

    # --- dispatch --------------------------------------------------------------------

    def handle(self, method: str, path: str, body: bytes = b"", content_type: str = "", query: str = "") -> Response:
        """Answer one request (``path`` without the query string, which is ``query``)."""
        try:
            if method == "GET":
                return self._get(path, query)
            if method == "POST":
                upload = self._uploads.get(path)
                if upload is not None:
                    if _media_type(content_type) != UPLOAD_TYPE:
                        return json_response(error_body(f"POST {path} needs Content-Type {UPLOAD_TYPE}"), status=415)
                    return self._reply(upload(body, query))
                handler = self._posts.get(path)
                if handler is None:
                    return json_response(error_body(f"no such endpoint: POST {path}", "NotFound"), status=404)
                if _media_type(content_type) != JSON_TYPE:
                    return json_response(error_body(f"POST needs Content-Type {JSON_TYPE}"), status=415)
                return self._reply(handler(fields.json_object(body)))
            return json_response(error_body(f"method {method} not allowed"), status=405)
        except Exception as error:
            status = status_for(error)
            if status >= 500:  # a bug, not the request's fault: keep the traceback, keep serving
                _log.exception("editor request %s %s failed", method, path)
            return error_response(error, status=status)

    def _reply(self, extra: Any) -> Response:
        reply = {"state": self.snapshot()}
        if isinstance(extra, dict):
            reply.update(extra)
        return json_response(reply)

    def snapshot(self) -> dict[str, Any]:
        """The state as the page reads it: :meth:`EditorState.snapshot` and the import's settings."""
        snapshot = self.state.snapshot()
        snapshot["import"] = {"available": False} if self.importer is None else self.importer.describe()
        return snapshot

    def _get(self, path: str, query: str = "") -> Response:
        if path == "/api/state":
            return json_response(self.snapshot())
        if path == "/api/mesh":
            version, decoded = self.state.current_mesh(mesh_quality(query))
            return json_response(mesh_payload(version, decoded))
        if path.startswith(ATTENTION_PREFIX):
            part = _path_index(path[len(ATTENTION_PREFIX) :], "attention")
            version, weights = self.state.attention(part)
            return json_response(attention_payload(version, part, weights))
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
        return json_response(error_body(f"not found: {path}", "NotFound"), status=404)

    def _static(self, relative: str) -> Response:
        target = (self.static_dir / relative).resolve()
        if not target.is_relative_to(self.static_dir) or not target.is_file():
            return json_response(error_body(f"not found: {relative}", "NotFound"), status=404)
        content_type = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        if target.suffix in (".js", ".mjs"):
            content_type = "text/javascript"
        return Response(status=200, body=target.read_bytes(), content_type=content_type)

    # --- POST handlers ---------------------------------------------------------------

    def _select(self, body: dict[str, Any]) -> Any:
        if "face" in body:
            version = fields.optional(body, "version", int)
            quality = fields.optional(body, "quality", str, FINAL)
            return self.state.select_face(fields.index(body, "face"), version, quality)
        if "part" not in body:
            raise BadRequest("select: give 'part' (an index or null) or 'face'")
        return self.state.select(None if body["part"] is None else fields.index(body, "part"))

    def _transform(self, body: dict[str, Any]) -> Any:
        mode = fields.field(body, "mode", str)
        part = fields.index(body, "part")
        delta = fields.field(body, "delta", dict)
        return {"applied": self.state.transform(mode, part, delta)}

    def _apply(self, body: dict[str, Any]) -> Any:
        op = fields.field(body, "op", str)
        params = fields.optional(body, "params", dict, default={})
        raw = fields.optional(body, "raw", bool, default=False)
        self.state.apply(op, params, raw=raw)

    def _copy(self, body: dict[str, Any]) -> Any:
        if body.get("offset") is None:
            return self.state.copy()
        return self.state.copy(fields.numbers(body, "offset", 3))

    def _mix(self, body: dict[str, Any]) -> Any:
        take = body.get("take")
        if take is None or take == "":
            raise BadRequest("mix: say which parts of the source to take ('take')")
        return self.state.mix(
            fields.field(body, "source", str),
            fields.part_selector(body, "take"),
            replace_selected=fields.optional(body, "replace_selected", bool, default=False),
            fit=fields.optional(body, "fit", str, default="auto"),
        )

    def _interpolate(self, body: dict[str, Any]) -> Any:
        try:
            t = float(fields.field(body, "t", (int, float)))
        except OverflowError as error:  # an integer beyond float range
            raise BadRequest("field 't' must be a fraction in [0, 1]") from error
        towards = None if body.get("towards") is None else fields.index(body, "towards")
        return self.state.interpolate(
            fields.field(body, "source", str),
            t,
            pose=fields.optional(body, "pose", bool, default=False),
            towards=towards,
            replace=fields.optional(body, "replace", bool, default=False),
        )

    def _add_source(self, body: dict[str, Any]) -> Any:
        spec = fields.field(body, "spec", str).strip()
        if not spec:
            raise BadRequest("sources: give a bundled sample (e.g. 'sample:chair') or a shape/session file path")
        if spec in BUNDLED and not (self.workspace.root / spec).exists():
            spec = SAMPLE_PREFIX + spec
        elif not spec.startswith(SAMPLE_PREFIX):
            spec = str(self.workspace.source_file(spec))
        return {"source": self.state.add_source(spec, fields.optional_text(body, "name"))}

    def _save(self, body: dict[str, Any]) -> Any:
        path = fields.optional_text(body, "path") or os.path.abspath(self.state.session_path)
        return {"saved": str(self.state.save(self.workspace.session_target(path)))}

    def _export(self, body: dict[str, Any]) -> Any:
        path = fields.optional_text(body, "path") or os.path.abspath(self.state.export_path)
        return {"exported": str(self.state.export(self.workspace.export_target(path)))}

    def _import(self, body: bytes, query: str) -> Any:
        if self.importer is None:
            raise ImportUnavailableError("import is off in this editor (no network to encode meshes with)")
        request = parse_import_query(query, self.importer.fit_seconds)
        with self.importer.exclusive():  # until the new session's file is written under its fresh name
            imported = self.importer.encode(body, request)
            session, export = self.workspace.fresh_session(self.state.session_path, request.stem)
            written = self.state.open_session(imported.shape, session, export)
        return {"imported": {**imported.summary(), "session": str(written)}}
