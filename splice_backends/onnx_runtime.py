"""``onnx``: the embed + decode path exported to ONNX and run by ONNX Runtime (CPU).

The model is exported when the backend is built (about a second, in memory: no file is
written, see :mod:`splice_backends.onnx_export`) and run with all of ORT's graph
optimisations (operator fusion, constant folding, layout changes). Caching and batching
are the torch backends' (:class:`~splice_backends.torch_backend.TorchBackend`): only the
two tensor hooks run ORT instead of torch.

fp32 only: ORT's CPU provider has no bf16 kernels for most of this graph, so
``precision="bf16"`` is refused and ``auto`` means fp32.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import onnxruntime as ort
import torch

from splice_backends.onnx_export import export_embed_decode
from splice_backends.torch_backend import TorchBackend
from splice_core.errors import InvalidValueError
from splice_core.precision import check_precision

PROVIDERS = ["CPUExecutionProvider"]


def session_options(threads: int) -> ort.SessionOptions:
    """ORT options: every graph optimisation, ``threads`` intra-op threads, no inter-op pool.

    The graph is one chain of operators per call, so inter-op parallelism has nothing
    to overlap; all threads go to the operators themselves. Idle workers sleep instead
    of spinning: a call decodes tens of thousands of points, so waking them costs
    nothing measurable, while spinning would take the cores from the mesher's NumPy
    work between calls.
    """
    if int(threads) != threads or threads < 1:
        raise InvalidValueError(f"threads must be a positive integer, got {threads!r}")
    options = ort.SessionOptions()
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.intra_op_num_threads = int(threads)
    options.inter_op_num_threads = 1
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return options


class OnnxRuntimeBackend(TorchBackend):
    """See module docstring.

    Args:
        model: a :class:`splice_neural.model.SpliceModel`.
        device: ``None``, ``"auto"`` or ``"cpu"`` (the CPU execution provider).
        batch_size: query points per decoder call.
        precision: ``fp32`` or ``auto`` (= fp32 here).
        threads: ORT intra-op threads; default ``torch.get_num_threads()``, so the
            backend uses the cores torch would.
    """

    name = "onnx"

    def __init__(
        self,
        model: Any,
        device: str | torch.device | None = None,
        batch_size: int | None = None,
        precision: str = "fp32",
        threads: int | None = None,
        autocast_bf16: bool = False,
    ) -> None:
        if device not in (None, "auto") and torch.device(device).type != "cpu":
            raise InvalidValueError(
                f"the onnx backend runs on the CPU (onnxruntime's CPU build), not {str(device)!r}; "
                "use --backend eager for a GPU"
            )
        if autocast_bf16 or check_precision(precision) == "bf16":
            raise InvalidValueError(
                "the onnx backend runs fp32 only (ONNX Runtime's CPU kernels have no bf16 path for this "
                "network); use --precision fp32, or --backend eager for bf16"
            )
        # No call padding: the kernel-per-shape cost it avoids is oneDNN's, not ONNX Runtime's.
        # Every part, always: the trace records one part count's branch, and the exported
        # graph has to take any number of parts (the eager backends restrict to the
        # nearest DEFAULT_ATTENTION_PARTS, which changes results only within its bound).
        super().__init__(
            model, device="cpu", batch_size=batch_size, precision="fp32", call_bucket=None, attention_parts=0
        )
        self.threads = int(threads) if threads is not None else torch.get_num_threads()
        embed_graph, decode_graph = export_embed_decode(self.model)
        options = session_options(self.threads)
        self._embed_session = ort.InferenceSession(embed_graph, options, providers=PROVIDERS)
        self._decode_session = ort.InferenceSession(decode_graph, options, providers=PROVIDERS)

    def _embed_tensors(self, z: torch.Tensor, g: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        (h,) = _run(self._embed_session, ["h"], z=z, g=g, valid=valid)
        return torch.from_numpy(h)

    def _decode_tensors(
        self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        logits, attention = _run(self._decode_session, ["logits", "attention"], h=h, valid=valid, points=points)
        return torch.from_numpy(logits), torch.from_numpy(attention)


def _run(session: ort.InferenceSession, outputs: list[str], **inputs: torch.Tensor) -> list[np.ndarray]:
    """Run ``session`` on the CPU tensors it takes.

    The exporter drops inputs a graph does not read (``valid`` in the embed graph of a
    model without cross-part mixing), so only the declared ones are fed.
    """
    wanted = {node.name for node in session.get_inputs()}
    feed = {name: np.ascontiguousarray(value.detach().numpy()) for name, value in inputs.items() if name in wanted}
    return session.run(outputs, feed)
