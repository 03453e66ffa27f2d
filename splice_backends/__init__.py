"""Decoder backends, registered as a SPLICE plugin like any third-party one."""

from __future__ import annotations

from splice_core.plugins import hookimpl


@hookimpl
def splice_register_backends() -> list[tuple[str, object]]:
    # Filled in by the backend modules once the decoder lands.
    return []
