"""Decoder precision: the names a user may ask for and the rule that resolves ``auto``.

``fp32`` is the reference. ``bf16`` runs the decoder's matrix products in bfloat16
(the torch backends' CPU/GPU autocast); it is only worth it on hardware with native
bf16 matrix units (Intel AMX, AVX-512-BF16) and only acceptable where it leaves the
surface where fp32 puts it. ``auto`` asks for bf16 when both hold: the hardware has the
units *and* a measurement of this network (``benchmarks/precision.py``: share of 64³
grid samples whose occupancy sign differs between bf16 and fp32) is at most
:data:`MAX_BF16_SIGN_FLIP_RATE`. An unmeasured network stays fp32.

Torch-free: the hardware check lives with the backends, the measurements with the
checkpoints (:mod:`splice_neural.precision`).
"""

from __future__ import annotations

from splice_core.errors import InvalidValueError

#: What ``--precision`` accepts.
PRECISIONS: tuple[str, ...] = ("fp32", "bf16", "auto")
#: Largest share of grid samples allowed to change occupancy sign for ``auto`` to pick bf16.
MAX_BF16_SIGN_FLIP_RATE = 0.001


def check_precision(value: object) -> str:
    """``value`` if it names a precision, else :class:`InvalidValueError` listing the choices."""
    if not isinstance(value, str) or value not in PRECISIONS:
        raise InvalidValueError(f"precision must be one of {', '.join(PRECISIONS)}; got {value!r}")
    return value


def choose_precision(requested: str, hardware_bf16: bool, sign_flip_rate: float | None) -> str:
    """The precision to run: ``"fp32"`` or ``"bf16"``.

    Args:
        requested: ``fp32``, ``bf16`` or ``auto``.
        hardware_bf16: the device has native bf16 matrix units.
        sign_flip_rate: the network's measured bf16 sign-flip share, or None if unmeasured.
    Raises:
        InvalidValueError: ``requested`` is not a precision.
    """
    if check_precision(requested) != "auto":
        return requested
    measured_ok = sign_flip_rate is not None and sign_flip_rate <= MAX_BF16_SIGN_FLIP_RATE
    return "bf16" if hardware_bf16 and measured_ok else "fp32"
