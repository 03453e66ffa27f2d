"""Process-group setup for data-parallel training under ``torchrun``.

``torchrun`` (``python -m torch.distributed.run``) sets ``RANK``, ``WORLD_SIZE``,
``LOCAL_RANK`` and ``LOCAL_WORLD_SIZE``; without them training runs as a single
process. The backend is gloo on CPU and nccl on CUDA.
"""

from __future__ import annotations

import os

import attrs
import torch
import torch.distributed as dist

from splice_backends.device import choose_device


def resolve_device(name: str, local_rank: int = 0) -> torch.device:
    """``"auto"`` -> ``cuda:<local_rank>`` when CUDA is available, else ``cpu``; otherwise
    :func:`splice_backends.device.choose_device` (which refuses CUDA where there is none)."""
    if name == "auto" and torch.cuda.is_available():
        return torch.device("cuda", local_rank % torch.cuda.device_count())
    return choose_device(name)


def available_cpus() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1


@attrs.frozen
class DistributedContext:
    """Where this process sits in the job.

    Attributes:
        rank: global rank (0 = main process: logs, validates, saves).
        world_size: number of processes.
        local_rank: rank on this machine (selects the GPU).
        local_world_size: processes on this machine (divides the CPU threads).
        device: this process's device.
    """

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    local_world_size: int = 1
    device: torch.device = attrs.field(factory=lambda: torch.device("cpu"))

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @classmethod
    def from_environment(cls, device: str = "auto") -> DistributedContext:
        """Read torchrun's variables and, for several processes, join the process group."""
        world_size = int(os.environ.get("WORLD_SIZE", "1"))
        rank = int(os.environ.get("RANK", "0"))
        local_rank = int(os.environ.get("LOCAL_RANK", "0"))
        local_world = int(os.environ.get("LOCAL_WORLD_SIZE", str(world_size)))
        resolved = resolve_device(device, local_rank)
        if world_size > 1 and not dist.is_initialized():
            backend = "nccl" if resolved.type == "cuda" else "gloo"
            if resolved.type == "cuda":
                torch.cuda.set_device(resolved)
            dist.init_process_group(backend=backend, init_method="env://")
        return cls(rank, world_size, local_rank, local_world, resolved)

    def broadcast_flags(self, flags: list[bool]) -> list[bool]:
        """Rank 0's decisions (stop, validate, save) for every process, so all agree."""
        if not self.distributed:
            return flags
        tensor = torch.tensor([int(f) for f in flags], dtype=torch.int64, device=self.device)
        dist.broadcast(tensor, src=0)
        return [bool(x) for x in tensor.tolist()]

    def mean(self, tensor: torch.Tensor) -> torch.Tensor:
        """Average a tensor over processes (identity for one process)."""
        if not self.distributed:
            return tensor
        tensor = tensor.clone()
        dist.all_reduce(tensor)
        return tensor / self.world_size

    def barrier(self) -> None:
        if self.distributed:
            dist.barrier()

    def close(self) -> None:
        """Leave the process group (if this process joined one)."""
        if self.distributed and dist.is_initialized():
            dist.destroy_process_group()
