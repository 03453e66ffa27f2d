"""Whether a device has native bf16 matrix units, and resolving ``precision`` for a backend."""

from __future__ import annotations

import warnings
from pathlib import Path

import torch

from splice_core.precision import choose_precision

#: /proc/cpuinfo flags of CPUs with bf16 matrix instructions (Sapphire Rapids AMX, Cooper Lake / Zen 4 AVX-512-BF16).
BF16_CPU_FLAGS = frozenset({"amx_bf16", "avx512_bf16"})


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> frozenset[str]:
    """The ``flags`` of the first CPU in ``cpuinfo`` (empty where there is no such file: macOS, Windows)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return frozenset()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            return frozenset(value.split())
    return frozenset()


def cpu_description(cpuinfo: Path = Path("/proc/cpuinfo")) -> dict[str, object]:
    """For benchmark reports: the CPU's model name and which bf16 matrix units it has.

    Timings on a CPU with AMX and on one with AVX-512-BF16 only are not comparable
    (bf16 GEMMs run about 5.6× and 2.4× fp32 on the two this project has met), so every
    benchmark that reports a bf16 rate says which it ran on.
    """
    model = "unknown"
    try:
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                model = value.strip()
                break
    except OSError:
        pass
    flags = cpu_flags(cpuinfo)
    return {"model": model, "amx_bf16": "amx_bf16" in flags, "avx512_bf16": "avx512_bf16" in flags}


def cpu_has_bf16_units() -> bool:
    """True when this CPU has AMX-BF16 or AVX-512-BF16.

    Asks torch's own CPU probe first (the one oneDNN's bf16 kernels dispatch on; private
    API, hence the fallback) and otherwise reads /proc/cpuinfo.
    """
    probes = [getattr(torch.cpu, name, None) for name in ("_is_amx_tile_supported", "_is_avx512_bf16_supported")]
    if all(callable(probe) for probe in probes):
        return any(probe() for probe in probes)
    return bool(cpu_flags() & BF16_CPU_FLAGS)


def device_has_bf16_units(device: torch.device) -> bool:
    """Native bf16 matrix units on ``device``: AMX/AVX-512-BF16 on CPU, bf16 tensor cores on CUDA."""
    if device.type == "cuda":
        return bool(torch.cuda.is_bf16_supported())
    return device.type == "cpu" and cpu_has_bf16_units()


def bf16_where_native(wanted: bool, device: torch.device) -> bool:
    """``wanted`` where ``device`` has native bf16 matrix units, else False.

    For the paths that default to bf16 for speed (fitting, evaluation): on a CPU
    without AMX or AVX-512-BF16 torch emulates bf16 matmuls, and they run far slower
    than fp32 (an AVX2 EPYC: 0.3 against 152 GFLOP/s; the shipped decoder 6k against
    45-70k points/s; a 10 s import fit 2 steps against 43).
    """
    return bool(wanted) and device_has_bf16_units(device)


def warn_if_bf16_emulated(device: torch.device, asked: str, remedy: str, stacklevel: int = 3) -> bool:
    """Warn (``RuntimeWarning``) that ``asked`` runs emulated bf16 when ``device`` has no
    bf16 matrix units; returns whether the device has them."""
    native = device_has_bf16_units(device)
    if not native:
        warnings.warn(
            f"{asked}, but this {device.type} device has no bf16 matrix units (on a CPU: AMX or "
            f"AVX-512-BF16): bf16 is emulated and runs about 10x slower than fp32 here; {remedy}",
            RuntimeWarning,
            stacklevel=stacklevel + 1,
        )
    return native


def resolve_precision(requested: str, device: torch.device, model: object) -> str:
    """``"fp32"`` or ``"bf16"`` for a torch backend on ``device`` around ``model``.

    ``auto`` reads the model's measured sign-flip share from its ``bf16_sign_flip_rate``
    attribute (set by :func:`splice_neural.decoding.load_model` for measured
    checkpoints; absent or None means unmeasured, so fp32). An explicit ``bf16`` is
    honoured everywhere, with a warning on a device without bf16 units (see
    :func:`bf16_where_native`).
    """
    rate = getattr(model, "bf16_sign_flip_rate", None)
    if requested == "bf16":
        hardware = warn_if_bf16_emulated(device, "precision bf16 was asked for", "use --precision auto or fp32")
    else:
        hardware = device_has_bf16_units(device) if requested == "auto" else False
    return choose_precision(requested, hardware, rate)
