"""Torch's process-wide settings for one run, restored afterwards.

Library code must not leave global state behind: a host application that trains a
model or builds one should find its RNG stream, thread count and denormal mode as it
left them. Entry points (the CLI) may set them for good; library code uses this.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def torch_run_state(threads: int = 0, seed: int | None = None, flush_denormal: bool = False) -> Iterator[None]:
    """Within the block: ``threads`` intra-op threads (0 leaves it), the CPU RNG seeded with
    ``seed`` (None leaves it), denormals flushed to zero if asked; all restored on exit."""
    old_threads = torch.get_num_threads()
    with torch.random.fork_rng(devices=[]):
        if seed is not None:
            torch.manual_seed(int(seed) % (2**63))
        if threads:
            torch.set_num_threads(int(threads))
        if flush_denormal:
            torch.set_flush_denormal(True)
        try:
            yield
        finally:
            torch.set_num_threads(old_threads)
            if flush_denormal:
                torch.set_flush_denormal(False)
