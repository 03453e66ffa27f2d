"""Decoder backends, registered as a SPLICE plugin like any third-party one.

Each registered factory is called as ``factory(model, device=None, **options)`` and
returns an object following :class:`splice_backends.protocol.DecoderBackend`.
"""

from __future__ import annotations

from splice_backends.eager import EagerBackend
from splice_backends.protocol import PARITY_ATOL, DecoderBackend, ShapeEmbedding
from splice_backends.torchscript import TorchScriptBackend
from splice_core.plugins import hookimpl

__all__ = ["PARITY_ATOL", "DecoderBackend", "EagerBackend", "ShapeEmbedding", "TorchScriptBackend"]


@hookimpl
def splice_register_backends() -> list[tuple[str, object]]:
    return [("eager", EagerBackend), ("torchscript", TorchScriptBackend)]
