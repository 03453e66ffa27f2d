"""The browser editor behind ``splice serve``.

* :mod:`.state` — :class:`EditorState`: editor, backend, selection and decode cache, no UI;
* :mod:`.gizmo` — one finished gizmo drag as one edit;
* :mod:`.app` — the HTTP API as plain functions; :mod:`.server` — serving it;
* :mod:`.backends` — checkpoint / random stand-in / :mod:`.proxy` box backend;
* ``static/`` — the page (plain ES modules) and a bundled, offline copy of three.js.

Embedding it::

    from splice_core import Editor, sample_shape
    from splice_core.server import EditorApp, EditorServer, EditorState, GaussianBoxBackend

    state = EditorState(Editor(sample_shape("chair")), GaussianBoxBackend(), resolution=64)
    with EditorServer(EditorApp(state), port=0) as server:
        print(server.url)
"""

from splice_core.server.app import EditorApp, Response
from splice_core.server.backends import BackendChoice, build_backend
from splice_core.server.proxy import GaussianBoxBackend
from splice_core.server.server import EditorServer
from splice_core.server.state import Decoded, EditorState

__all__ = [
    "BackendChoice",
    "Decoded",
    "EditorApp",
    "EditorServer",
    "EditorState",
    "GaussianBoxBackend",
    "Response",
    "build_backend",
]
