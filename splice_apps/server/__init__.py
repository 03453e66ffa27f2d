"""The browser editor behind ``splice serve``.

* :mod:`.state` — :class:`EditorState`: editor, backend, selection and decode cache, no UI;
* :mod:`.gizmo` — one finished gizmo drag as one edit;
* :mod:`.app` — the HTTP API as plain functions; :mod:`.server` — serving it;
* :mod:`.backends` — checkpoint / random stand-in / the registry's ``proxy`` box backend;
* ``static/`` — the page (plain ES modules) and a bundled, offline copy of three.js.

Embedding it::

    from splice_core import Editor, PluginRegistry, sample_shape
    from splice_apps.server import EditorApp, EditorServer, EditorState

    backend = PluginRegistry().create_backend("proxy")  # part boxes, no network
    state = EditorState(Editor(sample_shape("chair")), backend, resolution=64)
    with EditorServer(EditorApp(state), port=0) as server:
        print(server.url)
"""

from splice_apps.server.app import EditorApp, Response
from splice_apps.server.backends import BackendChoice, build_backend
from splice_apps.server.server import EditorServer
from splice_apps.server.state import Decoded, EditorState

__all__ = [
    "BackendChoice",
    "Decoded",
    "EditorApp",
    "EditorServer",
    "EditorState",
    "Response",
    "build_backend",
]
