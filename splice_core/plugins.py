"""Loading plugins and collecting the ops and backends they register.

Each :class:`PluginRegistry` owns its own ``pluggy.PluginManager``, so two registries
(and the editors that use them) in one process never see each other's plugins.

Load order: the built-in plugins (:data:`BUILTIN_PLUGINS`, named the way pytest names
its default plugins and loaded as entry points exactly like third-party ones, so the
core never imports them by name and works from a source tree without installed
metadata), then every entry point in the ``splice.plugins`` group unless the
environment variable :data:`DISABLE_AUTOLOAD_ENV` is set to a non-empty value, then the
plugins passed in explicitly. Loading a plugin imports no torch: the torch backends
import it when one is built.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping
from importlib.metadata import EntryPoint, entry_points
from types import MappingProxyType
from typing import Any

import pluggy

from splice_core import hookspecs
from splice_core.backend import DecoderBackend
from splice_core.errors import PluginError, UnknownBackendError
from splice_core.op import Operation, lookup_op

hookimpl = pluggy.HookimplMarker(hookspecs.PROJECT_NAME)

ENTRY_POINT_GROUP = "splice.plugins"
DISABLE_AUTOLOAD_ENV = "SPLICE_DISABLE_PLUGIN_AUTOLOAD"
BUILTIN_PLUGINS: tuple[str, ...] = ("splice_ops", "splice_backends")


def autoload_enabled() -> bool:
    """False when :data:`DISABLE_AUTOLOAD_ENV` is set (to anything but an empty string)."""
    return not os.environ.get(DISABLE_AUTOLOAD_ENV)


class PluginRegistry:
    """The plugins, ops and backends one editor uses.

    Args:
        plugins: extra plugin objects or modules to register (after the others).
        autoload: load ``splice.plugins`` entry points; default: unless
            ``SPLICE_DISABLE_PLUGIN_AUTOLOAD`` is set.
        builtins: load the built-in ops and backends.
    Raises:
        PluginError: a plugin fails to import, implements an unknown hook or a hook
            with wrong arguments, or registers an op or backend name that is taken.
    """

    def __init__(self, plugins: Iterable[Any] = (), autoload: bool | None = None, builtins: bool = True) -> None:
        self._manager = pluggy.PluginManager(hookspecs.PROJECT_NAME)
        self._manager.add_hookspecs(hookspecs)
        if builtins:
            for module_name in BUILTIN_PLUGINS:
                self._load(EntryPoint(name=module_name, value=module_name, group=ENTRY_POINT_GROUP), "built-in plugin")
        if autoload_enabled() if autoload is None else autoload:
            for entry in entry_points(group=ENTRY_POINT_GROUP):
                if self._manager.has_plugin(entry.name) or entry.value in BUILTIN_PLUGINS:
                    continue
                self._load(entry, "plugin")
        for plugin in plugins:
            self._register(plugin, None)
        try:
            self._manager.check_pending()
        except pluggy.PluginValidationError as error:
            raise PluginError(f"plugin {error.plugin!r} implements an unknown hook: {error}") from error
        self._ops = MappingProxyType(self._collect_ops())
        self._backends = MappingProxyType(self._collect_backends())

    def _load(self, entry: EntryPoint, origin: str) -> None:
        """Import one plugin (built-in or third-party: the same path) and register it."""
        try:
            plugin = entry.load()
        except Exception as error:
            raise PluginError(
                f"{origin} {entry.name!r} ({entry.value}) from entry point group {entry.group!r} "
                f"failed to import: {error}"
            ) from error
        self._register(plugin, entry.name)

    def _register(self, plugin: Any, name: str | None) -> None:
        try:
            self._manager.register(plugin, name=name)
        except (pluggy.PluginValidationError, ValueError) as error:
            raise PluginError(f"cannot register plugin {name or plugin!r}: {error}") from error

    def _collect_ops(self) -> dict[str, type[Operation]]:
        ops: dict[str, type[Operation]] = {}
        owners: dict[str, str] = {}
        for impl in self._manager.hook.splice_register_ops.get_hookimpls():
            owner = self._manager.get_name(impl.plugin) or repr(impl.plugin)
            for op_class in impl.function() or []:
                if not (isinstance(op_class, type) and issubclass(op_class, Operation)) or not op_class.name:
                    raise PluginError(f"plugin {owner!r} registered {op_class!r}, which is not a named Operation class")
                if op_class.name in ops:
                    raise PluginError(
                        f"duplicate op name {op_class.name!r}: registered by {owners[op_class.name]!r} and {owner!r}"
                    )
                ops[op_class.name] = op_class
                owners[op_class.name] = owner
        self._op_owners = MappingProxyType(owners)
        return ops

    def _collect_backends(self) -> dict[str, Any]:
        backends: dict[str, Callable[..., DecoderBackend]] = {}
        for impl in self._manager.hook.splice_register_backends.get_hookimpls():
            owner = self._manager.get_name(impl.plugin) or repr(impl.plugin)
            for name, factory in impl.function() or []:
                if name in backends:
                    raise PluginError(f"duplicate backend name {name!r} (second one from {owner!r})")
                backends[name] = factory
        return backends

    @property
    def hook(self) -> Any:
        """The pluggy hook relay (``registry.hook.splice_after_apply(...)``)."""
        return self._manager.hook

    @property
    def ops(self) -> Mapping[str, type[Operation]]:
        """Read-only ``name -> Operation class``."""
        return self._ops

    @property
    def op_owners(self) -> Mapping[str, str]:
        """Read-only ``op name -> plugin name`` that registered it."""
        return self._op_owners

    @property
    def backends(self) -> Mapping[str, Callable[..., DecoderBackend]]:
        """Read-only ``name -> backend factory``."""
        return self._backends

    @property
    def plugin_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self._manager.list_name_plugin())

    def op_class(self, name: str) -> type[Operation]:
        """Raises :class:`~splice_core.errors.UnknownOpError` listing known names."""
        return lookup_op(self._ops, name)

    def create_op(self, name: str, params: Mapping[str, Any] | None = None) -> Operation:
        """Build op ``name`` from plain parameters (validated by its constructor)."""
        return self.op_class(name).from_params(params or {})

    def create_backend(self, name: str, model: Any = None, device: Any = None, **options: Any) -> DecoderBackend:
        """Build backend ``name`` around ``model`` (``None`` for network-free backends).

        Raises:
            UnknownBackendError: no backend of that name is registered.
        """
        return self.backend_factory(name)(model, device=device, **options)

    def backend_factory(self, name: str) -> Callable[..., DecoderBackend]:
        try:
            return self._backends[name]
        except KeyError:
            raise UnknownBackendError(
                f"unknown backend {name!r}; registered backends: {', '.join(sorted(self._backends)) or 'none'}"
            ) from None
