"""Decoder backends, registered as a SPLICE plugin like any third-party one.

Each registered factory is called as ``factory(model, device=None, **options)`` and
returns an object following :class:`splice_core.backend.DecoderBackend`:

* ``eager`` — the model's own PyTorch modules (the reference);
* ``torchscript`` — the same modules compiled with ``torch.jit.script``;
* ``proxy`` — no network: each part drawn as the box its Gaussian describes.

Importing this package imports no torch: the torch backends are imported when one is
built, so the plugin loads (and ``proxy`` works) where torch is not installed.
"""

from __future__ import annotations

import importlib
from typing import Any

from splice_core.errors import MissingDependencyError
from splice_core.plugins import hookimpl


def _torch_backend(module: str, class_name: str) -> Any:
    """A factory that imports ``module`` on first use, with a clear error when torch is missing."""

    def build(model: Any, device: Any = None, **options: Any) -> Any:
        try:
            backend_class = getattr(importlib.import_module(module), class_name)
        except ModuleNotFoundError as error:
            if error.name != "torch":
                raise
            raise MissingDependencyError(
                f"the {class_name} needs PyTorch, which is not installed: pip install torch==2.13.0 "
                "(or use --backend proxy, which needs no network)"
            ) from error
        return backend_class(model, device=device, **options)

    build.__name__ = build.__qualname__ = class_name
    build.__doc__ = f"Build ``{module}.{class_name}(model, device, **options)``."
    return build


def _proxy_backend(model: Any = None, device: Any = None, **options: Any) -> Any:
    from splice_backends.proxy import GaussianBoxBackend

    return GaussianBoxBackend(**options)


@hookimpl
def splice_register_backends() -> list[tuple[str, object]]:
    return [
        ("eager", _torch_backend("splice_backends.eager", "EagerBackend")),
        ("torchscript", _torch_backend("splice_backends.torchscript", "TorchScriptBackend")),
        ("proxy", _proxy_backend),
    ]
