"""The field protocol the mesher consumes, and batched evaluation of it.

Any decoder plugs in through :data:`FieldFn`: a callable from query points to
occupancy logits and, optionally, per-point weights over parts. Nothing here knows
about networks, so analytic fields (tests, benchmarks) and every backend share one path.
"""

from __future__ import annotations

from collections.abc import Callable

import attrs
import numpy as np

from splice_core.errors import InvalidValueError

#: A field: ``points (N, 3) float32`` world coordinates ->
#: ``(logits (N,) float32, part_weights (N, P) float32 or None)``.
#: Logits are occupancy log-odds: 0 is probability 0.5 (the surface), positive is
#: inside. ``part_weights`` is e.g. the decoder's attention over parts; only its
#: argmax is used (to colour faces by part).
FieldFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray | None]]

#: Points per call of a field unless the caller says otherwise.
DEFAULT_BATCH_SIZE = 65536


@attrs.frozen(eq=False)
class FieldSamples:
    """A field evaluated at a set of points.

    Attributes:
        logits: (N,) float32 occupancy logits.
        part_weights: (N, P) float32 weights over parts, or None when the field has none
            or they were not requested.
    """

    logits: np.ndarray
    part_weights: np.ndarray | None


def _check_batch_size(batch_size: int) -> int:
    if int(batch_size) != batch_size or batch_size < 1:
        raise InvalidValueError(f"batch_size must be a positive integer, got {batch_size!r}")
    return int(batch_size)


def _check_output(logits: object, weights: object, n: int) -> tuple[np.ndarray, np.ndarray | None]:
    out = np.asarray(logits, dtype=np.float32).reshape(-1)
    if out.shape != (n,):
        raise InvalidValueError(f"field returned logits of shape {out.shape}, expected ({n},)")
    if not np.all(np.isfinite(out)):
        bad = int(np.count_nonzero(~np.isfinite(out)))
        raise InvalidValueError(f"field returned {bad} non-finite logits out of {n}")
    if weights is None:
        return out, None
    w = np.asarray(weights, dtype=np.float32)
    if w.ndim != 2 or w.shape[0] != n or w.shape[1] < 1:
        raise InvalidValueError(f"field returned part weights of shape {w.shape}, expected ({n}, P)")
    return out, w


def evaluate_field(
    field_fn: FieldFn,
    points: np.ndarray,
    *,
    batch_size: int = DEFAULT_BATCH_SIZE,
    want_weights: bool = False,
) -> FieldSamples:
    """Evaluate ``field_fn`` at ``points`` in batches of at most ``batch_size``.

    Args:
        field_fn: see :data:`FieldFn`.
        points: (N, 3) float world coordinates; passed on as contiguous float32.
        batch_size: maximum points per call.
        want_weights: keep the part weights (else they are dropped batch by batch).
    Returns:
        :class:`FieldSamples`; ``part_weights`` is None unless ``want_weights`` and the
        field returned weights for every batch.
    Raises:
        InvalidValueError: bad ``points`` or ``batch_size``; the field returned the wrong
            shape, or non-finite logits.
    """
    batch_size = _check_batch_size(batch_size)
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InvalidValueError(f"points must have shape (N, 3), got {pts.shape}")
    n = pts.shape[0]
    logits = np.empty(n, dtype=np.float32)
    weights: list[np.ndarray] | None = [] if want_weights else None
    for start in range(0, n, batch_size):
        chunk = np.ascontiguousarray(pts[start : start + batch_size], dtype=np.float32)
        out, w = _check_output(*field_fn(chunk), n=chunk.shape[0])
        logits[start : start + chunk.shape[0]] = out
        if weights is not None:
            if w is None:
                weights = None
            else:
                weights.append(w)
    if weights is None or n == 0:
        return FieldSamples(logits=logits, part_weights=None)
    return FieldSamples(logits=logits, part_weights=np.concatenate(weights, axis=0))
