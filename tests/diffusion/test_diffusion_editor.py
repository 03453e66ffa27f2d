"""``refine`` through the editor: recorded in history, and replayable from a saved session."""

from splice_core.editor import Editor
from splice_core.plugins import PluginRegistry, hookimpl
from splice_ops.refine import RefineOp


class _RefinePlugin:
    @hookimpl
    def splice_register_ops(self):
        return [RefineOp]


def _registry() -> PluginRegistry:
    registry = PluginRegistry(autoload=False)
    if "refine" in registry.ops:  # registered by splice_ops already
        return registry
    return PluginRegistry(plugins=[_RefinePlugin()], autoload=False)


def test_refine_in_history_replays_exactly(tmp_path, model, chairs):
    registry = _registry()
    editor = Editor(chairs[0], registry=registry, services={"diffusion": model})
    editor.apply("move", parts="leg", offset=[0.3, 0.0, 0.0])
    refined = editor.apply("refine", t=50, steps=5, keep="positions")
    assert refined != chairs[0]
    path = editor.save(tmp_path / "session.npz")
    reopened = Editor.open(path, registry=registry, services={"diffusion": model})
    assert reopened.shape == refined
    assert reopened.replay() == refined
