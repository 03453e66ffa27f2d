"""``refine`` through the editor: recorded in history, and replayable from a saved session."""

from splice_core.editor import Editor
from splice_core.errors import MissingServiceError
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


def test_vary_regenerates_only_the_chosen_codes(tmp_path, model, chairs):
    registry = PluginRegistry(autoload=False)
    editor = Editor(chairs[0], registry=registry, services={"diffusion": model})
    varied = editor.apply("vary", parts=[1], steps=5)
    original = chairs[0]
    assert varied.parts[1].g == original.parts[1].g and varied.parts[1].label == original.parts[1].label
    assert not (varied.parts[1].z == original.parts[1].z).all()
    assert all(varied.parts[i] is original.parts[i] for i in range(len(original)) if i != 1)
    again = editor.apply("vary", parts=[1], steps=5)  # a new step, a new seed: another variation
    assert not (again.parts[1].z == varied.parts[1].z).all()
    path = editor.save(tmp_path / "session.npz")
    assert Editor.open(path, registry=registry, services={"diffusion": model}).replay() == again
    editor.undo()
    editor.undo()
    assert editor.shape == original


def test_vary_without_a_model_or_with_a_deleted_part_fails_cleanly(model, chairs):
    import pytest

    editor = Editor(chairs[0], registry=PluginRegistry(autoload=False))
    with pytest.raises(MissingServiceError, match="diffusion model"):
        editor.apply("vary", parts=[0])
    editor = Editor(chairs[0], registry=PluginRegistry(autoload=False), services={"diffusion": model})
    editor.apply("delete", parts=[2])
    with pytest.raises(Exception, match="deleted|valid"):
        editor.apply("vary", parts=[2])
    assert len(editor.history.entries) == 1
