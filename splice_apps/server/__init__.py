"""The browser editor behind ``splice serve``.

* :mod:`.state` — :class:`EditorState`: editor, backend, selection and decode cache, no UI;
* :mod:`.gizmo` — one finished gizmo drag as one edit;
* :mod:`.app` — the HTTP API as plain functions (:mod:`.fields` reads requests,
  :mod:`.errors` maps errors to statuses, :mod:`.workspace` confines file paths);
* :mod:`.mesh_import` — an uploaded mesh file encoded and fitted as ``splice import``
  does it (:mod:`.import_request` reads the request), opened as a new session;
* :mod:`.server` — serving it with uvicorn and Starlette (:mod:`.asgi`): :mod:`.guard`
  (Host, Origin, token), :mod:`.limits` (body size, timeouts, connection cap),
  :mod:`.headers` (security headers), :mod:`.protocol` (the request-head deadline);
* :mod:`.backends` — checkpoint / random stand-in / the registry's ``proxy`` box backend;
* ``static/`` — the page (plain ES modules) and a bundled, offline copy of three.js.

Embedding it::

    from splice_core import Editor, PluginRegistry, sample_shape
    from splice_apps.server import EditorApp, EditorServer, EditorState

    backend = PluginRegistry().create_backend("proxy")  # part boxes, no network
    state = EditorState(Editor(sample_shape("chair")), backend, resolution=64)
    with EditorServer(EditorApp(state), port=0) as server:
        print(server.url)  # http://127.0.0.1:PORT/?token=...
"""

from splice_apps.server.app import EditorApp, Response
from splice_apps.server.backends import BackendChoice, build_backend
from splice_apps.server.decode_tier import Decoded
from splice_apps.server.limits import ServerLimits
from splice_apps.server.server import EditorServer
from splice_apps.server.state import EditorState
from splice_apps.server.workspace import Workspace

__all__ = [
    "BackendChoice",
    "Decoded",
    "EditorApp",
    "EditorServer",
    "EditorState",
    "Response",
    "ServerLimits",
    "Workspace",
    "build_backend",
]
