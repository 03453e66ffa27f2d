"""Saving and loading a :class:`History` (format ``splice-session``).

Every snapshot is stored, so a session loads bit-exactly even where a plugin that made
one of its edits is not installed; replay is a separate, checkable step.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from splice_core.errors import InvalidValueError, ShapeFileError
from splice_core.file_format import read_container, shape_from_record, shape_to_record, write_container
from splice_core.history import History, HistoryEntry

SESSION_FORMAT = "splice-session"


def save_session(history: History, path: str | os.PathLike[str], extra: dict[str, Any] | None = None) -> Path:
    """Atomically write the whole history (original, entries, cursor, cap)."""
    arrays, original_meta = shape_to_record(history.original, "original/")
    entries = []
    for k, entry in enumerate(history.entries):
        shape_arrays, shape_meta = shape_to_record(entry.shape, f"entry{k}/")
        arrays.update(shape_arrays)
        references = {}
        for name, reference in entry.references.items():
            ref_arrays, ref_meta = shape_to_record(reference, f"entry{k}/ref/{name}/")
            arrays.update(ref_arrays)
            references[name] = ref_meta
        entries.append(
            {
                "op": entry.op,
                "params": dict(entry.params),
                "seed": entry.seed,
                "shape": shape_meta,
                "references": references,
            }
        )
    header = {
        "format": SESSION_FORMAT,
        "original": original_meta,
        "entries": entries,
        "cursor": history.cursor,
        "max_length": history.max_length,
        "extra": extra or {},
    }
    return write_container(path, header, arrays)


def load_session(path: str | os.PathLike[str]) -> tuple[History, dict[str, Any]]:
    """Read a session file; returns the history and the ``extra`` dict saved with it.

    Raises:
        ShapeFileError, FileVersionError: unreadable, truncated, foreign or inconsistent file.
    """
    header, arrays = read_container(path, SESSION_FORMAT)
    try:
        original = shape_from_record(arrays, header["original"], "original/")
        entries = []
        for k, item in enumerate(header["entries"]):
            references = {
                name: shape_from_record(arrays, meta, f"entry{k}/ref/{name}/")
                for name, meta in item["references"].items()
            }
            entries.append(
                HistoryEntry(
                    op=str(item["op"]),
                    params=item["params"],
                    seed=item["seed"],
                    shape=shape_from_record(arrays, item["shape"], f"entry{k}/"),
                    references=references,
                )
            )
        history = History(original, entries, cursor=int(header["cursor"]), max_length=header.get("max_length"))
        extra = header.get("extra") or {}
        if not isinstance(extra, dict):
            raise InvalidValueError(f"extra: expected a JSON object, got {type(extra).__name__}")
    except (
        KeyError,
        TypeError,
        IndexError,
        AttributeError,
        InvalidValueError,
        OverflowError,
        RecursionError,
        ValueError,
    ) as error:
        raise ShapeFileError(f"{path}: malformed session data ({type(error).__name__}: {error})") from error
    return history, dict(extra)
