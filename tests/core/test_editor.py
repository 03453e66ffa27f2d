import attrs
import pytest

from splice_core import (
    Editor,
    InvalidValueError,
    OpContext,
    Operation,
    OpVetoedError,
    PartIndexError,
    PluginRegistry,
    UnknownLabelError,
    UnknownOpError,
    hookimpl,
)
from splice_core.op import parts_field
from splice_core.selection import select_parts
from tests.strategies import small_chair


@attrs.frozen
class FlattenOp(Operation):
    """A stand-in third-party op: squash parts flat in y."""

    name = "flatten"
    summary = "squash parts in y"
    parts: tuple = parts_field()

    def apply(self, shape, ctx):
        idx = select_parts(shape, self.parts)
        return shape.replace_parts(
            {
                i: shape.parts[i].with_pose(attrs.evolve(shape.parts[i].g, radii=shape.parts[i].g.radii * [1, 0.1, 1]))
                for i in idx
            }
        )


class FlattenPlugin:
    @hookimpl
    def splice_register_ops(self):
        return [FlattenOp]


@pytest.mark.parametrize(
    ("op", "params", "error", "message"),
    [
        ("move", {"parts": 0, "offset": (0, float("nan"), 0)}, InvalidValueError, "offset: must be finite"),
        ("move", {"parts": 0, "offset": (0, float("inf"), 0)}, InvalidValueError, "offset: must be finite"),
        ("move", {"parts": 12, "offset": (0, 1, 0)}, PartIndexError, "part index 12 out of range"),
        ("move", {"parts": "wing", "offset": (0, 1, 0)}, UnknownLabelError, "no valid part is labelled 'wing'"),
        ("teleport", {}, UnknownOpError, "unknown op 'teleport'; registered ops: copy, delete, interpolate, mix, move"),
        ("rotate", {"parts": 0, "quaternion": (0, 0, 0, 0)}, InvalidValueError, "quaternion: must not be all zeros"),
        ("mix", {"source": "nobody", "take": 0}, InvalidValueError, "no reference shape named 'nobody'"),
    ],
)
def test_bad_edits_raise_and_change_nothing(tmp_path, registry, op, params, error, message):
    editor = Editor(small_chair(), registry=registry)
    editor.apply("move", parts=0, offset=(0, 0.1, 0))
    saved = editor.save(tmp_path / "s.npz").read_bytes()
    shape, entries, cursor = editor.shape, editor.history.entries, editor.history.cursor
    with pytest.raises(error, match=message):
        editor.apply(op, **params)
    assert editor.shape is shape and editor.history.entries == entries and editor.history.cursor == cursor
    assert (tmp_path / "s.npz").read_bytes() == saved


def test_two_editors_with_different_plugins_do_not_interfere(registry):
    plain = Editor(small_chair(), registry=registry)
    extended = Editor(small_chair(), registry=PluginRegistry(plugins=[FlattenPlugin()], autoload=False))
    assert "flatten" in extended.ops and "flatten" not in plain.ops
    extended.apply("flatten", parts="leg")
    with pytest.raises(UnknownOpError):
        plain.apply("flatten", parts="leg")
    assert plain.shape == small_chair() and extended.history.cursor == 1
    assert extended.replay() == extended.shape


def test_apply_accepts_an_op_object_and_explicit_seed(registry):
    from splice_ops import MoveOp

    editor = Editor(small_chair(), registry=registry)
    editor.apply(MoveOp(parts="leg", offset=(0, 1, 0)), seed=42)
    assert editor.history.entries[0].seed == 42 and editor.history.entries[0].op == "move"
    with pytest.raises(InvalidValueError, match="not both"):
        editor.apply(MoveOp(parts=0, offset=(0, 1, 0)), parts=1)
    with pytest.raises(UnknownOpError):
        plain = Editor(small_chair(), registry=registry)
        plain.apply(FlattenOp(parts=0))


def test_default_seeds_are_deterministic_and_differ_per_step(registry):
    seeds = []
    for _ in range(2):
        editor = Editor(small_chair(), registry=registry, seed=3)
        editor.apply("move", parts=0, offset=(0, 1, 0))
        editor.apply("move", parts=0, offset=(0, 1, 0))
        seeds.append([e.seed for e in editor.history.entries])
    assert seeds[0] == seeds[1] and seeds[0][0] != seeds[0][1]


def test_validate_hook_can_veto_and_after_apply_observes():
    seen = []

    class Guard:
        @hookimpl
        def splice_validate_op(self, op, shape, ctx):
            if op.name == "delete":
                raise OpVetoedError("this host does not allow deleting parts")

        @hookimpl
        def splice_after_apply(self, op, before, after, ctx):
            seen.append((op.name, len(before), len(after), isinstance(ctx, OpContext)))

    editor = Editor(small_chair(), registry=PluginRegistry(plugins=[Guard()], autoload=False))
    with pytest.raises(OpVetoedError, match="does not allow deleting"):
        editor.apply("delete", parts=0)
    assert editor.history.cursor == 0 and seen == []
    editor.apply("copy", parts=0)
    assert seen == [("copy", 4, 5, True)]


def test_editor_rejects_non_shapes():
    with pytest.raises(InvalidValueError, match="needs a PartShape"):
        Editor("chair.npz")
    editor = Editor(small_chair(), registry=PluginRegistry(autoload=False))
    with pytest.raises(InvalidValueError, match="must be a PartShape"):
        editor.add_reference("x", None)
