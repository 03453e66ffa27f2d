"""The decoder's point-major layout against the part-major one it replaced, printed as one JSON object.

Until December 20 the decoder kept every per-point-and-part tensor part-major: scores
``(B, H, P, N)`` with the softmax over a middle axis, part-frame coordinates and
distances ``(B, P, N, ...)``, and the part-frame feature mixing as an einsum that
permutes ``(B, P, N, F)`` into a batched product. Now they are point-major,
``(B, N, H, P)`` and ``(B, N, P, ...)``, as the score GEMM produces them
(:class:`splice_neural.model.attention.MultiHeadAttention`). Both layouts compute the
same function with the same weights; this script runs both on the shipped checkpoint, in
one process, interleaved:

* decode: points per second of one decoder call (8192 points, the CPU batch) for the
  bundled sample chair (6 parts) and real test chair ``partnet_2320`` (19 parts, when
  the data folder is there), fp32 and bf16 autocast; best of ``--repeats`` rounds;
* train: seconds of one forward + backward through the decoder on a training-sized
  batch (8 shapes × 3072 points, bf16 autocast as training runs), the largest
  part count of the two shapes;
* agreement: largest logit and attention-weight difference between the two layouts.

    python benchmarks/decoder_layout.py [--data ../shared/data] [--repeats 10]

Timings are only meaningful on a quiet machine.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import time
from pathlib import Path

import torch
import torch.nn.functional as F

from splice_backends.hardware import cpu_description
from splice_neural.model.part_embedding import split_gaussian


def part_major_attention(attention, queries, keys, valid, distance, local):
    """The part-major attention as it was: distance (B, P, N), local (B, P, N, F)."""
    batch, length, _ = queries.shape
    parts = keys.shape[1]
    q = attention.to_q(queries)
    k = attention._block_diagonal(attention.to_k(keys))
    v = attention._block_diagonal(attention.to_v(keys))
    scores = torch.matmul(k, q.transpose(1, 2)).float() * attention.scale
    scores = scores.reshape(batch, attention.heads, parts, length)
    if distance is not None:
        weight = F.softplus(attention.bias_weight_raw).reshape(1, attention.heads, 1, 1)
        scores = scores - weight * distance.unsqueeze(1)
    scores = scores.masked_fill(~valid[:, None, :, None], attention.masked_score)
    weights = torch.softmax(scores, dim=2)
    flat = weights.to(v.dtype).reshape(batch, attention.heads * parts, length)
    out = torch.matmul(flat.transpose(1, 2), v)
    if attention.use_local and local is not None:
        mixed = torch.einsum("bhpn,bpnf->bhnf", weights.to(local.dtype), local)
        extra = torch.einsum("bhnf,hfd->bnhd", mixed, attention.local_proj.to(mixed.dtype))
        out = out + extra.reshape(batch, length, attention.heads * attention.head_dim).to(out.dtype)
    return attention.to_out(out), weights.mean(dim=1).transpose(1, 2)


def part_major_decode(decoder, h, valid, points):
    """The decoder's forward with the part-major attention (same modules, same weights)."""
    h, g_packed = split_gaussian(h, decoder.embed_dim)
    frame = decoder.part_frame(g_packed, points).transpose(1, 2)  # (B, P, N, 3), as it was computed
    distance = frame.pow(2).sum(-1).clamp_max(decoder.max_distance)
    local = None
    if decoder.use_local:
        local = decoder.local_features(frame.clamp(-decoder.local_clamp, decoder.local_clamp) * 0.25)
    phi = decoder.point_encoding(points)
    x = phi
    total = torch.zeros(points.shape[0], points.shape[1], h.shape[1])
    for index, block in enumerate(decoder.blocks):
        attended, weights = part_major_attention(
            block.attention, block.norm_q(x), block.norm_kv(h), valid, distance, local if index == 0 else None
        )
        x = x + attended
        x = x + block.ffn(x)
        total = total + weights
    logits = decoder.occupancy_mlp(torch.cat([phi, decoder.norm_out(x).to(phi.dtype)], dim=-1))
    return logits.squeeze(-1).float(), total / float(len(decoder.blocks))


def best_seconds(functions: dict, repeats: int) -> dict[str, float]:
    """Best wall time of each function over ``repeats`` interleaved rounds (after one warm-up)."""
    for function in functions.values():
        function()
    best = dict.fromkeys(functions, float("inf"))
    for _ in range(repeats):
        for name, function in functions.items():
            start = time.perf_counter()
            function()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def autocast(bf16: bool):
    return torch.autocast("cpu", dtype=torch.bfloat16) if bf16 else contextlib.nullcontext()


def benchmark_inputs(description: str, repeats: int):
    """Arguments (``--data``, ``--checkpoint``, ``--repeats``, ``--points``), the shipped
    model, an eager backend and the benchmark shapes: the bundled sample chair and real
    test chair ``partnet_2320`` when the data folder has it, as ``(name, shape)``."""
    from splice_neural.decoding import load_model, make_backend
    from splice_neural.encoding import encode_file
    from splice_neural.samples import encode_sample

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--data", default="../shared/data")
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--repeats", type=int, default=repeats)
    parser.add_argument("--points", type=int, default=8192)
    args = parser.parse_args()
    model = load_model(args.checkpoint)
    backend = make_backend("eager", model=model, device="cpu")
    shapes = [("sample-chair", encode_sample(model))]
    real = Path(args.data) / "chair" / "test" / "partnet_2320.npz"
    if real.is_file():
        shapes.append((real.name, encode_file(model, real)))
    return args, model, backend, shapes


def decode_row(name: str, bf16: bool, before: tuple, after: tuple, inputs: tuple, repeats: int) -> dict:
    """One decode comparison: ``before`` and ``after`` are ``(label, decode)`` with
    ``decode(h, valid, points) -> (logits, attention)``, timed interleaved on ``inputs``."""
    (old_name, old_decode), (new_name, new_decode) = before, after
    h, _, points = inputs
    with torch.inference_mode(), autocast(bf16):
        old, new = old_decode(*inputs), new_decode(*inputs)
        seconds = best_seconds({old_name: lambda: old_decode(*inputs), new_name: lambda: new_decode(*inputs)}, repeats)
    rates = {key: round(points.shape[1] / value) for key, value in seconds.items()}
    return {
        "shape": name,
        "parts": int(h.shape[1]),
        "precision": "bf16" if bf16 else "fp32",
        "points_per_second": rates,
        "speedup": round(rates[new_name] / rates[old_name], 3),
        "max_logit_difference": float((new[0] - old[0]).abs().max()),
        "max_attention_difference": float((new[1] - old[1]).abs().max()),
    }


def compare_decodes(backend, shapes, before: tuple, after: tuple, args, generator: torch.Generator) -> list[dict]:
    """:func:`decode_row` for every shape (``args.points`` uniform points in the
    decoding box each), fp32 then bf16."""
    rows = []
    for name, shape in shapes:
        h = backend.embed(shape).h
        valid = torch.ones(1, h.shape[1], dtype=torch.bool)
        points = torch.rand(1, args.points, 3, generator=generator) * 1.1 - 0.55
        for bf16 in (False, True):
            rows.append(decode_row(name, bf16, before, after, (h, valid, points), args.repeats))
    return rows


def main() -> None:
    args, model, backend, shapes = benchmark_inputs(__doc__.splitlines()[0], repeats=10)
    decoder = model.decoder
    generator = torch.Generator().manual_seed(0)
    report: dict = {
        "threads": torch.get_num_threads(),
        "cpu": cpu_description(),
        "points": args.points,
        "decode": [],
        "train": {},
    }

    before = ("part_major", lambda *a: part_major_decode(decoder, *a))
    report["decode"] = compare_decodes(backend, shapes, before, ("point_major", decoder), args, generator)

    # Training: forward + backward through the decoder, as a training step runs it.
    h = backend.embed(shapes[-1][1]).h.expand(8, -1, -1).clone().requires_grad_(True)
    valid = torch.ones(8, h.shape[1], dtype=torch.bool)
    points = torch.rand(8, 3072, 3, generator=generator) * 1.1 - 0.55

    def step(decode) -> None:
        with autocast(True):
            logits, attention = decode(h, valid, points)
            loss = logits.float().square().mean() + attention.square().mean()
        loss.backward()

    seconds = best_seconds(
        {
            "part_major": lambda: step(lambda *a: part_major_decode(decoder, *a)),
            "point_major": lambda: step(decoder),
        },
        max(3, args.repeats // 3),
    )
    report["train"] = {
        "shape": shapes[-1][0],
        "parts": int(h.shape[1]),
        "batch": [8, 3072],
        "seconds_forward_backward": {key: round(value, 4) for key, value in seconds.items()},
        "speedup": round(seconds["part_major"] / seconds["point_major"], 3),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
