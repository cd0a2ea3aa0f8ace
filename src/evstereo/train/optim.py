"""The optimizer side of a run: Adam, the learning-rate schedule, gradient norms."""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import nn

from evstereo.train.config import OptimizerConfig


def build_optimizer(
    net: nn.Module, opt: OptimizerConfig, total_steps: int, recon: nn.Module | None = None
) -> tuple[torch.optim.Adam, torch.optim.lr_scheduler.LambdaLR]:
    """Adam over ``net``'s parameters and its ``LambdaLR`` schedule (:func:`lr_factor`).

    A trainable reconstructor ``recon`` is a second parameter group at ``opt.recon_lr`` (or
    ``opt.lr``), on the same schedule.
    """
    groups: list[dict] = [{"params": list(net.parameters())}]
    if recon is not None:
        groups.append({"params": list(recon.parameters()), "lr": opt.recon_lr or opt.lr})
    optimizer = torch.optim.Adam(groups, lr=opt.lr, betas=opt.betas, weight_decay=opt.weight_decay)
    return optimizer, torch.optim.lr_scheduler.LambdaLR(optimizer, lr_factor(opt, total_steps))


def lr_factor(opt: OptimizerConfig, total_steps: int) -> Callable[[int], float]:
    """The multiplier of ``opt.lr`` at 0-based step ``k`` (for ``LambdaLR``).

    Linear warm-up ``(k + 1) / warmup_steps`` for ``k < warmup_steps``, then constant 1, a
    cosine from 1 to ``min_lr_ratio`` at the last step, or ``gamma ** (k' // step_size)``.
    """

    def factor(k: int) -> float:
        if k < opt.warmup_steps:
            return (k + 1) / opt.warmup_steps
        k -= opt.warmup_steps
        if opt.schedule == "cosine":
            span = max(1, total_steps - opt.warmup_steps - 1)
            cos = 0.5 * (1.0 + math.cos(math.pi * min(1.0, k / span)))
            return opt.min_lr_ratio + (1.0 - opt.min_lr_ratio) * cos
        if opt.schedule == "step":
            return opt.gamma ** (k // opt.step_size)
        return 1.0

    return factor


def grad_norm(net: nn.Module, clip: float | None) -> torch.Tensor:
    """The global L2 norm of the gradients (clipped to ``clip`` first when given)."""
    params = [p for p in net.parameters() if p.grad is not None]
    if not params:
        return torch.zeros(())
    if clip is not None:
        return torch.nn.utils.clip_grad_norm_(params, clip)
    return torch.linalg.vector_norm(torch.stack([p.grad.detach().norm() for p in params]))


def bad_gradients(net: nn.Module) -> list[str]:
    """Names of the parameters whose gradient holds a NaN or an infinity."""
    return [
        name
        for name, p in net.named_parameters()
        if p.grad is not None and not bool(torch.isfinite(p.grad).all())
    ]
