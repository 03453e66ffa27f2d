"""``Editor``: the facade a host application embeds.

It holds one shape's history, its own plugin registry and its reference shapes; it has
no global state, so several editors with different plugin sets can live in one
process. Every method either succeeds completely or leaves the editor as it was.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from splice_core.errors import InvalidValueError
from splice_core.file_format import load_shape, peek_format, save_shape
from splice_core.history import History, HistoryEntry
from splice_core.op import OpContext, Operation
from splice_core.plugins import PluginRegistry
from splice_core.session_file import SESSION_FORMAT, load_session, save_session
from splice_core.shape import PartShape


class Editor:
    """Edit one shape with undo/redo.

    Args:
        shape: the shape to start from.
        registry: plugins to use (default: built-ins plus installed entry points).
        max_history: cap on the number of undoable edits (None = unlimited).
        seed: base seed; edit ``k`` gets a seed derived from ``(seed, k)`` unless one is given.
        services: passed to ops through their context (e.g. ``{"backend": ...}``).
    """

    def __init__(
        self,
        shape: PartShape,
        registry: PluginRegistry | None = None,
        max_history: int | None = None,
        seed: int = 0,
        services: Mapping[str, Any] | None = None,
    ) -> None:
        if not isinstance(shape, PartShape):
            raise InvalidValueError(f"Editor needs a PartShape, got {type(shape).__name__}")
        self.registry = registry if registry is not None else PluginRegistry()
        self.history = History(shape, max_length=max_history)
        self.seed = int(seed)
        self.services = dict(services or {})
        self._references: dict[str, PartShape] = {}

    # --- opening and saving --------------------------------------------------------

    @classmethod
    def open(cls, path: str | os.PathLike[str], registry: PluginRegistry | None = None, **kwargs: Any) -> Editor:
        """Open a session file (with its history) or a shape file (fresh history)."""
        if peek_format(path) == SESSION_FORMAT:
            history, extra = load_session(path)
            editor = cls(history.original, registry=registry, seed=int(extra.get("seed", 0)), **kwargs)
            editor.history = history
            return editor
        return cls(load_shape(path), registry=registry, **kwargs)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Atomically save the session (history included)."""
        return save_session(self.history, path, extra={"seed": self.seed})

    def save_shape(self, path: str | os.PathLike[str]) -> Path:
        """Atomically save only the current shape."""
        return save_shape(self.shape, path)

    # --- state ---------------------------------------------------------------------

    @property
    def shape(self) -> PartShape:
        return self.history.current

    @property
    def ops(self) -> Mapping[str, type[Operation]]:
        return self.registry.ops

    @property
    def references(self) -> Mapping[str, PartShape]:
        return dict(self._references)

    def add_reference(self, name: str, shape: PartShape) -> None:
        """Make ``shape`` available to ops (e.g. as a ``mix`` source) under ``name``."""
        if not isinstance(shape, PartShape):
            raise InvalidValueError(f"reference {name!r} must be a PartShape, got {type(shape).__name__}")
        self._references[str(name)] = shape

    # --- editing -------------------------------------------------------------------

    def next_seed(self) -> int:
        """The seed the next edit gets by default: derived from the base seed and step."""
        return int(np.random.SeedSequence([self.seed, self.history.cursor]).generate_state(1)[0])

    def apply(self, op: str | Operation, seed: int | None = None, **params: Any) -> PartShape:
        """Apply an op by name (with parameters) or an op object; record it; return the new shape.

        Raises:
            UnknownOpError, InvalidValueError, PartIndexError, UnknownLabelError,
            OpVetoedError: the edit is rejected and nothing changes.
        """
        if isinstance(op, Operation):
            if params:
                raise InvalidValueError("apply: pass parameters either in the op object or as keywords, not both")
            if type(op) is not self.registry.ops.get(op.name):
                self.registry.op_class(op.name)  # unknown name: a clear error
        else:
            op = self.registry.create_op(op, params)
        seed = self.next_seed() if seed is None else int(seed)
        names = op.referenced_shapes()
        ctx = OpContext(seed=seed, shapes={n: self._reference(n) for n in names}, services=self.services)
        before = self.shape
        self.registry.hook.splice_validate_op(op=op, shape=before, ctx=ctx)
        after = op.apply(before, ctx)
        self.history.push(HistoryEntry(op=op.name, params=op.params(), seed=seed, shape=after, references=ctx.shapes))
        self.registry.hook.splice_after_apply(op=op, before=before, after=after, ctx=ctx)
        return after

    def _reference(self, name: str) -> PartShape:
        try:
            return self._references[name]
        except KeyError:
            raise InvalidValueError(
                f"no reference shape named {name!r}; add one with add_reference "
                f"(have: {sorted(self._references) or 'none'})"
            ) from None

    def undo(self) -> PartShape:
        return self.history.undo()

    def redo(self) -> PartShape:
        return self.history.redo()

    def replay(self) -> PartShape:
        """Re-run the applied edits from the original and check they reproduce the shape."""
        return self.history.replay(self.registry, services=self.services)
