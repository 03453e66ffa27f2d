"""Hook specifications: everything a SPLICE plugin can provide or observe.

A plugin is a module or object with functions marked ``@hookimpl`` (import it from
``splice_core.plugins``). Declare it in your package's ``pyproject.toml``::

    [project.entry-points."splice.plugins"]
    my_ops = "my_package.my_ops"

The built-in ops (``splice_ops``) and backends (``splice_backends``) are plugins
written exactly this way.
"""

from __future__ import annotations

from typing import Any

import pluggy

PROJECT_NAME = "splice"

hookspec = pluggy.HookspecMarker(PROJECT_NAME)


@hookspec
def splice_register_ops() -> list[type]:
    """Return the operation classes this plugin provides.

    Returns:
        A list of :class:`splice_core.op.Operation` subclasses. Each class's ``name``
        must be unique among all loaded plugins; a duplicate is rejected with
        :class:`splice_core.errors.PluginError`.
    """


@hookspec
def splice_register_backends() -> list[tuple[str, Any]]:
    """Return the decoder backends this plugin provides.

    Returns:
        A list of ``(name, factory)`` pairs. ``factory(model, device=None, **options)``
        builds an object following :class:`splice_core.backend.DecoderBackend` (``model``
        is ``None`` for network-free backends). Names must be unique. Import heavy
        dependencies (torch) inside the factory, so loading the plugin stays cheap.
    """


@hookspec
def splice_validate_op(op: Any, shape: Any, ctx: Any) -> None:
    """Called before an edit is applied; raise to veto it.

    Args:
        op: the :class:`~splice_core.op.Operation` about to run.
        shape: the :class:`~splice_core.shape.PartShape` it will run on.
        ctx: the :class:`~splice_core.op.OpContext` it will get.

    Raise :class:`splice_core.errors.OpVetoedError` with a reason to refuse the edit;
    the editor's shape and history stay unchanged.
    """


@hookspec
def splice_after_apply(op: Any, before: Any, after: Any, ctx: Any) -> None:
    """Called after an edit succeeded and was recorded.

    Args:
        op: the :class:`~splice_core.op.Operation` that ran.
        before: the :class:`~splice_core.shape.PartShape` it ran on.
        after: the shape it produced (now the editor's current shape).
        ctx: the :class:`~splice_core.op.OpContext` it got.

    Observers must not mutate anything; exceptions propagate to the caller but the
    edit stays recorded.
    """
