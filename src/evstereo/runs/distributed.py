"""Distributed set-up from torchrun's environment variables (``RANK``, ``WORLD_SIZE``, ...).

A run launched by ``torchrun --nproc_per_node K`` sees ``WORLD_SIZE=K`` and gets a process group
(``gloo`` on the CPU, ``nccl`` on CUDA); a plain ``evstereo train`` is a world of one and sets
nothing up.
"""

from __future__ import annotations

import inspect
import os
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import nn
from torch.nn.parallel import DistributedDataParallel

from evstereo.errors import ConfigError, TrainingError


@dataclass(frozen=True)
class DistContext:
    """Where this process stands in the run.

    Attributes:
        rank: global rank (0 logs and writes checkpoints).
        local_rank: rank on this machine (picks the CUDA device).
        world_size: number of processes.
        device: the torch device this process trains on.
        backend: the process group's backend, or ``None`` for a world of one.
    """

    rank: int
    local_rank: int
    world_size: int
    device: torch.device
    backend: str | None

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1


def _env_int(name: str, default: int) -> int:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        return int(raw)
    except ValueError as exc:
        raise ConfigError(f"environment variable {name} must be an integer, got {raw!r}") from exc


def pick_device(device: str, local_rank: int = 0) -> torch.device:
    """``"auto"`` -> CUDA when available else CPU; ``"cuda"`` -> ``cuda:<local_rank>``.

    Raises:
        ConfigError: ``"cuda"`` asked for but unavailable.
    """
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda":
        if not torch.cuda.is_available():
            raise ConfigError("device 'cuda' was asked for but torch sees no CUDA device")
        return torch.device("cuda", local_rank % torch.cuda.device_count())
    if device != "cpu":
        raise ConfigError(f"device must be 'auto', 'cpu' or 'cuda', got {device!r}")
    return torch.device("cpu")


def setup_distributed(device: str) -> DistContext:
    """Read torchrun's variables and, for a world of several, start the process group.

    Args:
        device: the config's ``"auto"`` | ``"cpu"`` | ``"cuda"``.

    Returns:
        The :class:`DistContext`. Call :func:`teardown_distributed` at the end.
    """
    world_size = _env_int("WORLD_SIZE", 1)
    rank = _env_int("RANK", 0)
    local_rank = _env_int("LOCAL_RANK", rank)
    torch_device = pick_device(device, local_rank)
    if world_size <= 1:
        return DistContext(0, 0, 1, torch_device, None)
    if not 0 <= rank < world_size:
        raise ConfigError(f"RANK={rank} is outside [0, WORLD_SIZE={world_size})")
    backend = "nccl" if torch_device.type == "cuda" else "gloo"
    if torch_device.type == "cuda":
        torch.cuda.set_device(torch_device)
    if not dist.is_initialized():
        dist.init_process_group(backend=backend, rank=rank, world_size=world_size)
    return DistContext(rank, local_rank, world_size, torch_device, backend)


def teardown_distributed(ctx: DistContext) -> None:
    """Destroy the process group that :func:`setup_distributed` started."""
    if ctx.distributed and dist.is_initialized():
        dist.destroy_process_group()


def any_true(flag: bool, ctx: DistContext) -> bool:
    """True when ``flag`` is true on any rank (one all-reduce; local otherwise)."""
    if not ctx.distributed:
        return flag
    t = torch.tensor([1.0 if flag else 0.0], device=ctx.device)
    dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return bool(t.item() > 0)


def gather_objects(obj: Any, ctx: DistContext) -> list[Any]:
    """Every rank's ``obj``, in rank order (``[obj]`` for a world of one)."""
    if not ctx.distributed:
        return [obj]
    out: list[Any] = [None] * ctx.world_size
    dist.all_gather_object(out, obj)
    return out


def barrier(ctx: DistContext) -> None:
    """Wait for every rank (no-op for a world of one)."""
    if ctx.distributed:
        dist.barrier()


def broadcast_object(obj: Any, ctx: DistContext) -> Any:
    """Rank 0's ``obj`` on every rank."""
    if not ctx.distributed:
        return obj
    box = [obj]
    dist.broadcast_object_list(box, src=0)
    return box[0]


def wrap_ddp(model: nn.Module, device: torch.device, find_unused: bool) -> nn.Module:
    """DistributedDataParallel around ``model``; BatchNorm statistics stay per rank (rank 0's
    are saved), as the buffers are synchronised at start only."""
    params = inspect.signature(DistributedDataParallel.__init__).parameters
    no_sync = (
        {"forward_sync_buffers": False}
        if "forward_sync_buffers" in params
        else {"broadcast_buffers": False}  # torch < 2.15
    )
    return DistributedDataParallel(
        model,
        device_ids=[device.index] if device.type == "cuda" else None,
        find_unused_parameters=find_unused,
        **no_sync,
    )


def average_gradients(module: nn.Module, ctx: DistContext) -> None:
    """All-reduce the gradients of a module that DDP does not wrap to their mean over ranks
    (no-op for a world of one)."""
    if not ctx.distributed:
        return
    for p in module.parameters():
        if p.grad is not None:
            dist.all_reduce(p.grad, op=dist.ReduceOp.SUM)
            p.grad.div_(ctx.world_size)


def check_replicas(net: nn.Module, ctx: DistContext, step: int) -> None:
    """Raise TrainingError unless every rank holds the same weights (DDP keeps them equal)."""
    with torch.no_grad():
        checksum = float(sum(p.detach().double().sum() for p in net.parameters()))
    sums = gather_objects(checksum, ctx)
    if len(set(sums)) != 1:
        raise TrainingError(f"the DDP replicas disagree after step {step}: weight sums {sums}")
