"""Masked multi-head attention that also returns its weights (TorchScript-compatible).

Written out by hand (rather than ``nn.MultiheadAttention``) because the decoder needs
the per-point attention over parts for the guiding loss and for colouring faces, and
the set of parts is small (tens), so the score matrix is cheap.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from splice_core.errors import InvalidValueError

#: Score given to masked (invalid) keys; finite so a set with no valid part stays finite.
MASKED_SCORE = -1.0e9
#: softplus(-1.4) ≈ 0.22: at the endpoint radius (d² = 1.75² ≈ 3) the bias is about -0.7.
INITIAL_BIAS_RAW = -1.4
#: torch's CPU softmax over a last axis shorter than this is not vectorised.
CPU_SOFTMAX_LANES = 16
#: Score of the windowed attention's "nothing here" key at initialisation: e^-4 of a part
#: at its centre, so a decoder trained without it starts close to where it was.
INITIAL_NULL_SCORE = -4.0
#: u = d²/R² is clamped below 1 inside the window's log (exactly 1 is masked anyway).
WINDOW_CLAMP = 1.0 - 1.0e-6
#: Shifted scores are clamped here before exp: exp(-80) is still a normal float32, and
#: denormal results (far parts, scores down to -2000) make exp 3-10× slower.
SOFTMAX_FLOOR = -80.0
#: The local features are mixed over fewer kept parts than this by one multiply-add per
#: part, else by a batched product: torch's CPU batched product of 8192 (4, K) × (K, 33)
#: matrices takes 3.0-5.4 ms for K = 1-3 and 1.1-1.6 ms for K = 4-8, the multiply-adds
#: 0.3-1.2 ms for K = 1-3 and 1.4-3.6 ms for K = 4-8 (2 threads, fp32, two runs of
#: ``benchmarks/local_mixing.py``). A windowed decoder keeps 1-4 parts per call.
MIX_LOOP_PARTS = 4


def mix_by_multiply_adds(weights: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
    """``Σ_k w_hk · local_k`` by one broadcast multiply-add per part (see :data:`MIX_LOOP_PARTS`).

    Args:
        weights: (B, N, H, K); local: (B, N, K, F), K ≥ 1.
    Returns:
        (B, N, H, F), what ``torch.matmul(weights, local)`` gives.
    """
    mixed = weights[:, :, :, 0].unsqueeze(-1) * local[:, :, 0].unsqueeze(2)
    for part in range(1, local.shape[2]):
        mixed = mixed.addcmul_(weights[:, :, :, part].unsqueeze(-1), local[:, :, part].unsqueeze(2))
    return mixed


def softmax_last(scores: torch.Tensor, lanes: int = CPU_SOFTMAX_LANES, floor: float = SOFTMAX_FLOOR) -> torch.Tensor:
    """Softmax over the last axis (the parts), written out where torch's own is slow.

    On a CPU with fewer than ``lanes`` (16) parts, torch's softmax over ``(8192, 8, P)``
    scores takes 4.2 ms at P = 6 (2 threads) against 0.8 ms written out (max shift,
    clamp at ``floor``, exp and normalise in place); from 16 parts on the two are level.
    The clamp changes a weight by at most e⁻⁸⁰ of the largest (a masked part gets at
    most that, not exactly 0). Under autograd torch's own is used: its fused backward
    makes a training step faster than the written-out one would. So is it in an ONNX
    export: the trace would fix the branch for the example's part count, and ONNX
    Runtime has its own softmax.
    """
    if scores.is_cuda or scores.requires_grad or torch.jit.is_tracing() or scores.shape[-1] >= lanes:
        return torch.softmax(scores, dim=-1)
    shifted = scores - scores.amax(dim=-1, keepdim=True)
    shifted.clamp_min_(floor).exp_()
    return shifted.div_(shifted.sum(dim=-1, keepdim=True))


def softmax_with_null(
    scores: torch.Tensor, null: torch.Tensor, lanes: int = CPU_SOFTMAX_LANES, floor: float = SOFTMAX_FLOOR
) -> tuple[torch.Tensor, torch.Tensor]:
    """Softmax over the parts and one more key, ``softmax([scores, null])`` split in two.

    Args:
        scores: (B, N, H, P); null: (B, N, H, 1), the windowed attention's "nothing here".
    Returns:
        weights (B, N, H, P) and the null key's weight (B, N, H, 1).

    Written out (same shift, clamp and normalisation as :func:`softmax_last`) where that
    one is: concatenating the null key and slicing it off again cost two copies of the
    scores, and the sliced weights were not contiguous, so every product with them
    copied them once more.
    """
    if scores.is_cuda or scores.requires_grad or torch.jit.is_tracing() or scores.shape[-1] + 1 >= lanes:
        both = torch.softmax(torch.cat([scores, null], dim=-1), dim=-1)
        return both[..., :-1], both[..., -1:]
    top = torch.maximum(scores.amax(dim=-1, keepdim=True), null)
    weights = (scores - top).clamp_min_(floor).exp_()
    null_weight = (null - top).clamp_min_(floor).exp_()
    total = weights.sum(dim=-1, keepdim=True).add_(null_weight)
    return weights.div_(total), null_weight.div_(total)


class MultiHeadAttention(nn.Module):
    """Queries (B, N, Dq) attend to keys/values (B, P, Dkv) with a (B, P) validity mask.

    Returns the output (B, N, Dq) and the head-averaged weights (B, N, P) in float32.
    Scores and softmax are computed in float32 even under bf16 autocast.

    Implementation: with few keys (parts) per query, per-head batched matrix products
    are tiny. Instead the keys and values are laid out block-diagonally over heads,
    ``(B, H·P, Dq)``, so the scores of all heads are one GEMM and the weighted sum is
    another. Everything stays point-major, ``(B, N, H, P)``: the scores come out of the
    GEMM in that layout and the weights go back into it without a transpose, which on a
    CPU saves a copy of the (N, H·P) weights per layer. With :func:`softmax_last`, a
    decoder call is level with the part-major layout it replaced at bf16 on 6 parts,
    1.17× faster on 19, and 1.3× faster at fp32 (``benchmarks/decoder_layout.py``).
    """

    def __init__(
        self,
        query_dim: int,
        kv_dim: int,
        heads: int,
        distance_bias: bool = False,
        local_dim: int = 0,
        window: float = 0.0,
    ) -> None:
        super().__init__()
        if query_dim % heads:
            raise InvalidValueError(f"heads ({heads}) must divide query_dim ({query_dim})")
        self.heads = heads
        self.head_dim = query_dim // heads
        self.scale = self.head_dim**-0.5
        self.masked_score = MASKED_SCORE
        self.to_q = nn.Linear(query_dim, query_dim, bias=False)
        self.to_k = nn.Linear(kv_dim, query_dim, bias=False)
        self.to_v = nn.Linear(kv_dim, query_dim, bias=False)
        self.to_out = nn.Linear(query_dim, query_dim)
        self.register_buffer("head_eye", torch.eye(heads), persistent=False)
        # Per-head weight w_h = softplus(raw) of the distance bias -w_h·d²; a buffer (not
        # trained) when the bias is off, so every parameter gets a gradient under DDP.
        self.use_local = local_dim > 0
        # (H, F, d): per-head map of attention-mixed part-frame features (see forward).
        if self.use_local:
            self.local_proj = nn.Parameter(torch.randn(heads, local_dim, self.head_dim) * 0.02)
        else:
            self.register_buffer("local_proj", torch.zeros(heads, 1, self.head_dim), persistent=False)
        # The window (see ModelConfig.attention_window): 1/R² and the "nothing here" key's
        # score and value per head; buffers (not in the state dict) when it is off.
        self.use_window = window > 0.0 and distance_bias
        self.inverse_window_sq = 1.0 / (window * window) if self.use_window else 0.0
        self.window_clamp = WINDOW_CLAMP
        self.mix_loop_parts = MIX_LOOP_PARTS
        if self.use_window:
            self.null_score = nn.Parameter(torch.full((heads,), INITIAL_NULL_SCORE))
            self.null_value = nn.Parameter(torch.zeros(query_dim))
        else:
            self.register_buffer("null_score", torch.zeros(heads), persistent=False)
            self.register_buffer("null_value", torch.zeros(query_dim), persistent=False)
        raw = torch.full((heads,), INITIAL_BIAS_RAW)
        if distance_bias:
            self.bias_weight_raw = nn.Parameter(raw)
        else:
            self.register_buffer("bias_weight_raw", raw, persistent=False)

    def _block_diagonal(self, x: torch.Tensor) -> torch.Tensor:
        """(B, P, H·d) -> (B, H·P, H·d): row ``h·P + p`` holds head h's slice of x[p]."""
        batch, parts, _ = x.shape
        per_head = x.reshape(batch, parts, self.heads, self.head_dim).permute(0, 2, 1, 3)
        eye = self.head_eye.to(x.dtype).reshape(1, self.heads, 1, self.heads, 1)
        blocks = per_head.unsqueeze(3) * eye  # (B, H, P, H, d)
        return blocks.reshape(batch, self.heads * parts, self.heads * self.head_dim)

    def _local_projection(self) -> torch.Tensor:
        """``local_proj`` (H, F, d) as one block-diagonal (H·F, H·d) matrix."""
        rows = self.local_proj
        heads, features, dim = rows.shape
        eye = self.head_eye.to(rows.dtype).reshape(heads, 1, heads, 1)
        return (rows.unsqueeze(2) * eye).reshape(heads * features, heads * dim)

    def window_bias(self, distance: torch.Tensor) -> torch.Tensor:
        """The window's score term, (B, N, P) from squared distances (B, N, P): ``log (1 -
        u)²`` with ``u = d²/R²``, and :data:`MASKED_SCORE` from ``u = 1`` on (no weight).
        The clamp keeps log1p finite there, so no NaN reaches the gradient."""
        u = distance * self.inverse_window_sq
        window = 2.0 * torch.log1p(-u.clamp_max(self.window_clamp))
        return window.masked_fill(u >= 1.0, self.masked_score)

    def forward(
        self,
        queries: torch.Tensor,
        keys: torch.Tensor,
        valid: torch.Tensor,
        distance: torch.Tensor | None = None,
        local: torch.Tensor | None = None,
        selected: torch.Tensor | None = None,
        window_bias: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """
        Args:
            queries: (B, N, Dq)
            keys: (B, P, Dkv) (also the values)
            valid: (B, P) bool; False keys get no weight.
            distance: optional (B, N, P) float32 squared distances (B, N, K with
                ``selected``); adds ``-w_h·d`` to head h's scores.
            local: optional per point-and-part features (B, N, P, F) (B, N, K, F with
                ``selected``); each head adds ``(Σ_p w_hp · local_p) @ local_proj[h]`` to its output.
            selected: optional (B, N, K) int64: each point attends only to these K
                parts (see :class:`~splice_neural.model.decoder.OccupancyDecoder`);
                every other part gets weight 0.
            window_bias: optional :meth:`window_bias` of ``distance``, when the caller
                has it already (it is the same in every layer).
        Returns:
            output (B, N, Dq), weights (B, N, P) float32 (mean over heads).
        """
        batch, length, _ = queries.shape
        parts = keys.shape[1]
        q = self.to_q(queries)  # (B, N, Dq)
        # The 1/√d scale goes on the (few) keys, not on the (N, H·P) scores: one pass
        # over the scores fewer; exact when d is a power of 4 (the shipped d = 16: ×0.25).
        k = self._block_diagonal(self.to_k(keys) * self.scale)  # (B, H·P, Dq)
        v = self._block_diagonal(self.to_v(keys))
        scores = torch.matmul(q, k.transpose(1, 2)).float()  # (B, N, H·P)
        scores = scores.reshape(batch, length, self.heads, parts)
        key_valid = valid[:, None, None, :]  # (B, 1, 1, P)
        index = torch.zeros(0, dtype=torch.long, device=queries.device)
        if selected is not None:
            # The scores GEMM over all parts is cheap; what a restriction saves is the
            # per-(point, part) work after it (bias, softmax, the local features' mixing).
            index = selected.unsqueeze(2).expand(batch, length, self.heads, selected.shape[-1])
            scores = scores.gather(3, index)  # (B, N, H, K)
            if torch.jit.is_tracing() or not bool(valid.all()):
                key_valid = valid[:, None, :].expand(batch, length, parts).gather(2, selected).unsqueeze(2)
        if distance is not None:
            weight = F.softplus(self.bias_weight_raw).reshape(1, 1, self.heads, 1)
            scores = torch.addcmul(scores, distance.unsqueeze(2), weight, value=-1.0)
            if self.use_window:
                if window_bias is None:
                    window_bias = self.window_bias(distance)
                scores = scores + window_bias.unsqueeze(2)
        # Decoding passes only valid parts, so the mask is skipped when it masks nothing
        # (a pass over the scores); a trace keeps it, to stay general.
        if torch.jit.is_tracing() or not bool(valid.all()):
            scores = scores.masked_fill(~key_valid, self.masked_score)
        null_weight: torch.Tensor | None = None  # (B, N, H, 1) with the window
        if self.use_window:
            null = self.null_score.to(scores.dtype).reshape(1, 1, self.heads, 1).expand(batch, length, self.heads, 1)
            weights, null_weight = softmax_with_null(scores, null)
        else:
            weights = softmax_last(scores)  # (B, N, H, P), or (B, N, H, K) over the selected parts
        all_weights = weights
        if selected is not None:
            all_weights = torch.zeros(batch, length, self.heads, parts, dtype=weights.dtype, device=weights.device)
            all_weights = all_weights.scatter(3, index, weights)
        out = torch.matmul(all_weights.reshape(batch, length, self.heads * parts).to(v.dtype), v)  # (B, N, Dq)
        if null_weight is not None:
            nothing = null_weight * self.null_value.reshape(1, 1, self.heads, self.head_dim)  # (B, N, H, d)
            out = out + nothing.reshape(batch, length, self.heads * self.head_dim).to(out.dtype)
        if self.use_local and local is not None:
            # One tensor, not its three Fourier pieces apart: with the few parts a windowed
            # decoder restricts to, one batched product of all F features costs about
            # what one piece's did (and the concatenation less than the two saved).
            weights_local = weights.to(local.dtype)
            # A trace would fix the loop's length (the export's part count): it keeps the product.
            if not torch.jit.is_tracing() and local.shape[2] < self.mix_loop_parts:
                mixed = mix_by_multiply_adds(weights_local, local)
            else:
                mixed = torch.matmul(weights_local, local)  # (B, N, H, F): Σ_p w_hp · local_p
            extra = torch.matmul(mixed.reshape(batch, length, -1), self._local_projection())
            out = out + extra.to(out.dtype)
        return self.to_out(out), all_weights.mean(dim=2)


class FeedForward(nn.Module):
    """Pre-LayerNorm GELU MLP: (..., D) -> (..., D)."""

    def __init__(self, dim: int, multiplier: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.fc1 = nn.Linear(dim, dim * multiplier)
        self.act = nn.GELU()
        self.fc2 = nn.Linear(dim * multiplier, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(self.act(self.fc1(self.norm(x))))


class CrossAttentionBlock(nn.Module):
    """Pre-LN block: ``x += Attn(LN(x), LN(h)); x += FFN(x)``. No self-attention among x."""

    def __init__(
        self,
        dim: int,
        kv_dim: int,
        heads: int,
        ffn_multiplier: int,
        distance_bias: bool = False,
        local_dim: int = 0,
        window: float = 0.0,
    ) -> None:
        super().__init__()
        self.norm_q = nn.LayerNorm(dim)
        self.norm_kv = nn.LayerNorm(kv_dim)
        self.attention = MultiHeadAttention(dim, kv_dim, heads, distance_bias, local_dim, window)
        self.ffn = FeedForward(dim, ffn_multiplier)

    def forward(
        self,
        x: torch.Tensor,
        parts: torch.Tensor,
        valid: torch.Tensor,
        distance: torch.Tensor | None = None,
        local: torch.Tensor | None = None,
        selected: torch.Tensor | None = None,
        window_bias: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, N, D), parts (B, P, Dkv), valid (B, P), distance (B, N, P) or None,
        local: (B, N, P, F) or None, selected (B, N, K) or None (then distance
        and local hold the K selected parts), window_bias like distance or None -> x (B,
        N, D), weights (B, N, P)."""
        attended, weights = self.attention(
            self.norm_q(x), self.norm_kv(parts), valid, distance, local, selected, window_bias
        )
        x = x + attended
        x = x + self.ffn(x)
        return x, weights


class SelfAttentionBlock(nn.Module):
    """Pre-LN self-attention over a masked set (the ablation across part embeddings)."""

    def __init__(self, dim: int, heads: int, ffn_multiplier: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.attention = MultiHeadAttention(dim, dim, heads)
        self.ffn = FeedForward(dim, ffn_multiplier)

    def forward(self, x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """x (B, P, D), valid (B, P) -> (B, P, D)."""
        normed = self.norm(x)
        attended, _ = self.attention(normed, normed, valid)
        x = x + attended
        return x + self.ffn(x)
