from pathlib import Path

import pytest

from splice_core.errors import InvalidValueError
from splice_neural.bundled import DEFAULT_CHECKPOINT_DIR, FAST_CHECKPOINT_DIR, resolve_checkpoint
from splice_neural.decoding import load_model


def test_a_checkpoint_value_is_a_folder_or_a_bundled_name(tmp_path, monkeypatch):
    assert resolve_checkpoint(None) == DEFAULT_CHECKPOINT_DIR
    assert resolve_checkpoint("default") == DEFAULT_CHECKPOINT_DIR
    assert resolve_checkpoint(Path("fast")) == FAST_CHECKPOINT_DIR
    monkeypatch.chdir(tmp_path)
    (tmp_path / "fast").mkdir()  # a folder of that name in the working directory wins
    assert resolve_checkpoint("fast") == Path("fast")
    assert resolve_checkpoint("elsewhere/ckpt") == Path("elsewhere/ckpt")


def test_an_unknown_checkpoint_name_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InvalidValueError, match="no-such-checkpoint"):
        load_model("no-such-checkpoint")
