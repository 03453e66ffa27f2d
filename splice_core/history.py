"""Operation history: immutable snapshots, a cursor, undo/redo and exact replay."""

from __future__ import annotations

import json
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import attrs

from splice_core.errors import HistoryError, InvalidValueError
from splice_core.op import OpContext
from splice_core.shape import PartShape


def _json_params(value: Mapping[str, Any]) -> Mapping[str, Any]:
    params = dict(value)
    try:  # parameters must survive a JSON round trip unchanged to be replayable
        if json.loads(json.dumps(params)) != params:
            raise InvalidValueError(f"op parameters do not round-trip through JSON: {params!r}")
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"op parameters are not plain JSON data: {error}") from error
    return MappingProxyType(params)


@attrs.frozen
class HistoryEntry:
    """One applied edit.

    Attributes:
        op: op name, as registered.
        params: its parameters as JSON data (``Operation.params()``).
        seed: the ``OpContext.seed`` it ran with.
        shape: the shape it produced.
        references: the reference shapes it read (e.g. a ``mix`` donor), by name.
    """

    op: str
    params: Mapping[str, Any] = attrs.field(
        converter=_json_params, eq=attrs.cmp_using(eq=lambda a, b: dict(a) == dict(b))
    )
    seed: int = attrs.field(converter=int)
    shape: PartShape
    references: Mapping[str, PartShape] = attrs.field(
        factory=dict,
        converter=lambda v: MappingProxyType(dict(v)),
        eq=attrs.cmp_using(eq=lambda a, b: dict(a) == dict(b)),
    )


class History:
    """Snapshots of a shape's edits with a cursor.

    ``entries[:cursor]`` are applied; ``entries[cursor:]`` can be redone. A new edit
    after an undo drops the redo branch. With ``max_length`` set, the oldest edits are
    folded into the original shape once the list grows past it, so replay still works.
    """

    def __init__(
        self,
        original: PartShape,
        entries: list[HistoryEntry] | None = None,
        cursor: int | None = None,
        max_length: int | None = None,
    ) -> None:
        if max_length is not None and max_length < 1:
            raise InvalidValueError(f"max_length must be at least 1, got {max_length}")
        self._original = original
        self._entries = list(entries or [])
        self._cursor = len(self._entries) if cursor is None else cursor
        if not 0 <= self._cursor <= len(self._entries):
            raise InvalidValueError(f"history cursor {self._cursor} outside 0..{len(self._entries)}")
        self.max_length = max_length

    @property
    def original(self) -> PartShape:
        return self._original

    @property
    def entries(self) -> tuple[HistoryEntry, ...]:
        return tuple(self._entries)

    @property
    def cursor(self) -> int:
        """Number of applied entries."""
        return self._cursor

    @property
    def current(self) -> PartShape:
        return self._entries[self._cursor - 1].shape if self._cursor else self._original

    @property
    def can_undo(self) -> bool:
        return self._cursor > 0

    @property
    def can_redo(self) -> bool:
        return self._cursor < len(self._entries)

    def push(self, entry: HistoryEntry) -> None:
        """Record a new edit, dropping any redo branch and applying the length cap."""
        del self._entries[self._cursor :]
        self._entries.append(entry)
        self._cursor += 1
        if self.max_length is not None:
            while len(self._entries) > self.max_length:
                self._original = self._entries.pop(0).shape
                self._cursor -= 1

    def undo(self) -> PartShape:
        if not self.can_undo:
            raise HistoryError("nothing to undo")
        self._cursor -= 1
        return self.current

    def redo(self) -> PartShape:
        if not self.can_redo:
            raise HistoryError("nothing to redo")
        self._cursor += 1
        return self.current

    def replay(self, registry: Any, services: Mapping[str, Any] | None = None, check: bool = True) -> PartShape:
        """Re-run the applied edits from the original shape.

        Args:
            registry: a :class:`~splice_core.plugins.PluginRegistry` that knows every op used.
            services: passed to each op's context (e.g. a backend for ``refine``).
            check: compare each step with its recorded snapshot.
        Raises:
            HistoryError: a step does not reproduce its snapshot.
        """
        shape = self._original
        for step, entry in enumerate(self._entries[: self._cursor]):
            op = registry.create_op(entry.op, entry.params)
            shape = op.apply(shape, OpContext(seed=entry.seed, shapes=entry.references, services=services or {}))
            if check and shape != entry.shape:
                raise HistoryError(f"replay diverged at step {step + 1} ({entry.op}): result differs from the record")
        return shape
