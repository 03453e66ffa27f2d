import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from splice_core import Editor, History, HistoryEntry, HistoryError, OpContext, SpliceError
from tests.strategies import small_chair

OPS = st.one_of(
    st.builds(lambda o: ("move", {"parts": "leg", "offset": o}), st.tuples(*[st.floats(-0.2, 0.2)] * 3)),
    st.builds(lambda d: ("rotate", {"parts": 1, "axis": (1, 0, 0), "degrees": d}), st.floats(-90, 90)),
    st.builds(lambda f: ("scale", {"parts": 0, "factors": f}), st.floats(0.5, 2.0)),
    st.just(("copy", {"parts": 0, "offset": (0, -0.2, 0)})),
    st.just(("delete", {"parts": -1})),
)
ACTIONS = st.lists(st.one_of(OPS, st.just("undo"), st.just("redo")), max_size=25)


def apply_actions(editor, actions):
    """Run actions on the editor and on a plain list model; return both final states."""
    snapshots, cursor = [editor.shape], 0
    for action in actions:
        if action == "undo":
            if cursor == 0:
                with pytest.raises(HistoryError, match="nothing to undo"):
                    editor.undo()
            else:
                cursor -= 1
                editor.undo()
        elif action == "redo":
            if cursor == len(snapshots) - 1:
                with pytest.raises(HistoryError, match="nothing to redo"):
                    editor.redo()
            else:
                cursor += 1
                editor.redo()
        else:
            name, params = action
            try:
                expected = editor.registry.create_op(name, params).apply(snapshots[cursor], OpContext())
            except SpliceError as error:  # e.g. deleting a deleted part: rejected, nothing changes
                entries = editor.history.entries
                with pytest.raises(type(error)):
                    editor.apply(name, **params)
                assert editor.history.entries == entries and editor.shape == snapshots[cursor]
                continue
            editor.apply(name, **params)
            del snapshots[cursor + 1 :]
            snapshots.append(expected)
            cursor += 1
        assert editor.shape == snapshots[cursor]
        assert editor.history.cursor == cursor
    return snapshots, cursor


@given(ACTIONS)
def test_random_sequences_land_on_the_right_snapshot(registry, actions):
    editor = Editor(small_chair(), registry=registry)
    apply_actions(editor, actions)
    assert editor.replay() == editor.shape


def test_new_edit_after_undo_drops_redo_branch(registry):
    editor = Editor(small_chair(), registry=registry)
    editor.apply("move", parts=0, offset=(0, 1, 0))
    editor.apply("move", parts=0, offset=(0, 1, 0))
    editor.undo()
    assert editor.history.can_redo
    editor.apply("delete", parts=1)
    assert not editor.history.can_redo and len(editor.history.entries) == 2
    assert [e.op for e in editor.history.entries] == ["move", "delete"]


def test_length_cap_folds_old_edits_into_the_original(registry):
    editor = Editor(small_chair(), registry=registry, max_history=3)
    for k in range(5):
        editor.apply("move", parts=0, offset=(0, 0.1 * (k + 1), 0))
    assert len(editor.history.entries) == 3 and editor.history.cursor == 3
    np.testing.assert_allclose(editor.history.original[0].g.center, [0, 0.3, 0])
    assert editor.replay() == editor.shape
    for _ in range(3):
        editor.undo()
    with pytest.raises(HistoryError):
        editor.undo()


def test_replay_detects_a_tampered_record(registry):
    editor = Editor(small_chair(), registry=registry)
    editor.apply("move", parts=0, offset=(0, 1, 0))
    entry = editor.history.entries[0]
    forged = HistoryEntry(op=entry.op, params={**entry.params, "offset": [0, 2, 0]}, seed=entry.seed, shape=entry.shape)
    history = History(editor.history.original, [forged])
    with pytest.raises(HistoryError, match="replay diverged at step 1"):
        history.replay(registry)


def test_history_rejects_bad_arguments():
    with pytest.raises(ValueError, match="max_length"):
        History(small_chair(), max_length=0)
