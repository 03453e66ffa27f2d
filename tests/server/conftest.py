"""Fixtures for the editor server tests: a fast state on the box proxy, a tiny random model."""

import pytest

from splice_apps.server import EditorState
from splice_backends.proxy import GaussianBoxBackend
from splice_core import Editor, PluginRegistry
from splice_core.samples import geometric_chair

#: Coarse enough to decode in well under a second, fine enough for a leg to have faces.
TEST_RESOLUTION = 32


@pytest.fixture
def make_state(tmp_path):
    """Build an EditorState on the bundled chair (built-in ops only), the box proxy and ``tmp_path`` files."""

    def make(shape=None, backend=None, resolution=TEST_RESOLUTION, **kwargs):
        editor = Editor(shape if shape is not None else geometric_chair(), registry=PluginRegistry(autoload=False))
        editor.add_reference("original", editor.history.original)
        return EditorState(
            editor,
            backend if backend is not None else GaussianBoxBackend(),
            resolution=resolution,
            session_path=tmp_path / "edit.session.npz",
            export_path=tmp_path / "edit.glb",
            **kwargs,
        )

    return make


@pytest.fixture
def state(make_state):
    return make_state()
