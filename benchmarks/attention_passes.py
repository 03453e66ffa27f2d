"""Two passes fewer over the attention scores: the decoder before and after, printed as one JSON object.

Until December 20 (second session) every attention layer scaled its ``(B, N, H, P)``
scores by ``1/√d`` and masked the invalid parts, one pass over the scores each, even
though decoding only ever passes valid parts. Now the scale goes on the keys (``P`` rows,
exact for the shipped ``d = 16``) and the mask is skipped when every part is valid
(:class:`splice_neural.model.attention.MultiHeadAttention`). This script runs the
shipped decoder with both forwards, same modules and weights, interleaved in one process:

* decode: points per second of one decoder call (8192 points, the CPU batch), best of
  ``--repeats`` rounds, for the bundled sample chair (6 parts) and real test chair
  ``partnet_2320`` (19 parts, when the data folder is there), fp32 and bf16 autocast;
* agreement: largest logit and attention-weight difference between the two (0 expected).

    python benchmarks/attention_passes.py [--data ../shared/data] [--repeats 20]

Timings are only meaningful on a quiet machine.
"""

from __future__ import annotations

import json
import types

import torch
import torch.nn.functional as F

from splice_backends.hardware import cpu_description
from splice_neural.model.attention import softmax_last


def scaled_and_masked_forward(self, queries, keys, valid, distance=None, local=None, selected=None, window_bias=None):
    """``MultiHeadAttention.forward`` as it was: scale and mask passes over the scores
    (before nearest-part restrictions and attention windows, so it refuses both)."""
    if selected is not None or self.use_window:
        raise NotImplementedError("the forward of December 20 had no nearest-part restriction and no window")
    batch, length, _ = queries.shape
    parts = keys.shape[1]
    q = self.to_q(queries)
    k = self._block_diagonal(self.to_k(keys))
    v = self._block_diagonal(self.to_v(keys))
    scores = torch.matmul(q, k.transpose(1, 2)).float()
    scores = scores.reshape(batch, length, self.heads, parts) * self.scale
    if distance is not None:
        weight = F.softplus(self.bias_weight_raw).reshape(1, 1, self.heads, 1)
        scores = torch.addcmul(scores, distance.unsqueeze(2), weight, value=-1.0)
    scores = scores.masked_fill(~valid[:, None, None, :], self.masked_score)
    weights = softmax_last(scores)
    out = torch.matmul(weights.reshape(batch, length, self.heads * parts).to(v.dtype), v)
    if self.use_local and local is not None:
        mixed = torch.matmul(weights.to(local.dtype), local)
        extra = torch.matmul(mixed.reshape(batch, length, -1), self._local_projection())
        out = out + extra.to(out.dtype)
    return self.to_out(out), weights.mean(dim=2)


class PreviousForward:
    """Context manager: the decoder's attention layers run :func:`scaled_and_masked_forward`."""

    def __init__(self, decoder) -> None:
        self.layers = [block.attention for block in decoder.blocks]

    def __enter__(self) -> None:
        for layer in self.layers:
            layer.forward = types.MethodType(scaled_and_masked_forward, layer)

    def __exit__(self, *exc) -> None:
        for layer in self.layers:
            del layer.forward


def main() -> None:
    from decoder_layout import benchmark_inputs, compare_decodes  # beside this script

    args, model, backend, shapes = benchmark_inputs(__doc__.splitlines()[0], repeats=20)
    decoder = model.decoder
    generator = torch.Generator().manual_seed(0)
    report: dict = {"threads": torch.get_num_threads(), "cpu": cpu_description(), "points": args.points}

    def previous(*inputs):
        with PreviousForward(decoder):
            return decoder(*inputs)

    report["decode"] = compare_decodes(backend, shapes, ("previous", previous), ("now", decoder), args, generator)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
