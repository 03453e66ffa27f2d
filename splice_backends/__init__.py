"""Decoder backends, registered as a SPLICE plugin like any third-party one.

Each registered factory is called as ``factory(model, device=None, **options)`` and
returns an object following :class:`splice_core.backend.DecoderBackend`:

* ``eager`` — the model's own PyTorch modules (the reference);
* ``torchscript`` — the same modules compiled with ``torch.jit.script``;
* ``onnx`` — the same path exported to ONNX and run by ONNX Runtime (CPU, fp32; the
  optional extra ``pip install "splice3d[onnx]"``);
* ``proxy`` — no network: each part drawn as the box its Gaussian describes.

Importing this package imports no torch: the torch backends are imported when one is
built, so the plugin loads (and ``proxy`` works) where torch is not installed. A
backend whose packages are missing raises :class:`MissingDependencyError` naming the
``pip install`` that fixes it.
"""

from __future__ import annotations

import importlib
from typing import Any

from splice_core.errors import MissingDependencyError
from splice_core.plugins import hookimpl

#: What to install for each package a backend may miss: top-level module -> pip arguments.
INSTALL_HINTS = {
    "torch": "torch==2.13.0",
    "onnxruntime": "onnxruntime onnx",
    "onnx": "onnxruntime onnx",
}


def _torch_backend(module: str, class_name: str) -> Any:
    """A factory that imports ``module`` on first use, with a clear error when a package is missing."""

    def build(model: Any, device: Any = None, **options: Any) -> Any:
        try:
            backend_class = getattr(importlib.import_module(module), class_name)
            return backend_class(model, device=device, **options)
        except ModuleNotFoundError as error:
            missing = (error.name or "").partition(".")[0]
            if missing not in INSTALL_HINTS:
                raise
            raise MissingDependencyError(
                f"the {class_name} needs {missing}, which is not installed: pip install {INSTALL_HINTS[missing]} "
                "(or use --backend proxy, which needs no network)"
            ) from error

    build.__name__ = build.__qualname__ = class_name
    build.__doc__ = f"Build ``{module}.{class_name}(model, device, **options)``."
    return build


def _proxy_backend(model: Any = None, device: Any = None, precision: str = "fp32", **options: Any) -> Any:
    from splice_backends.proxy import GaussianBoxBackend
    from splice_core.precision import check_precision

    check_precision(precision)  # the boxes are float64 NumPy: every precision draws the same
    return GaussianBoxBackend(**options)


@hookimpl
def splice_register_backends() -> list[tuple[str, object]]:
    return [
        ("eager", _torch_backend("splice_backends.eager", "EagerBackend")),
        ("torchscript", _torch_backend("splice_backends.torchscript", "TorchScriptBackend")),
        ("onnx", _torch_backend("splice_backends.onnx_runtime", "OnnxRuntimeBackend")),
        ("proxy", _proxy_backend),
    ]
