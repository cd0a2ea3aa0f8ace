"""Matching costs: correlation volumes, correlation at per-pixel samples, soft-argmin.

Convention (``docs/conventions.md``): left pixel ``x`` matches right pixel ``x - d``. Scores are
similarities (higher = better match); :func:`soft_argmin` turns them into a disparity.

``"normalized"`` correlation is ``temperature * cos(f_l, f_r)`` of L2-normalised features;
``"mean"`` is the mean over channels of ``f_l * f_r`` (AANet's). In a quick CPU-scale trial
supervised pre-training collapsed to a constant disparity with ``"mean"`` (docs/networks.md).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.errors import ShapeError


def _check_features(left: torch.Tensor, right: torch.Tensor) -> None:
    if left.ndim != 4 or left.shape != right.shape:
        raise ShapeError(
            f"left and right features must both be (N, C, H, W) of one shape, got "
            f"{tuple(left.shape)} and {tuple(right.shape)}"
        )


def correlation_volume(left: torch.Tensor, right: torch.Tensor, num_disp: int) -> torch.Tensor:
    """Mean-of-products correlation at integer disparities ``0 .. num_disp - 1``.

    Args:
        left, right: ``(N, C, H, W)`` features of the two views.
        num_disp: ``D``, the number of candidates.

    Returns:
        ``(N, D, H, W)``: ``out[:, d, y, x] = mean_c left[:, c, y, x] * right[:, c, y, x - d]``,
        zero where ``x - d < 0``.

    Examples:
        >>> f = torch.ones(1, 2, 3, 4)
        >>> correlation_volume(f, f, 3)[0, :, 0].tolist()
        [[1.0, 1.0, 1.0, 1.0], [0.0, 1.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0]]
    """
    _check_features(left, right)
    N, _, H, W = left.shape
    volume = left.new_zeros(N, num_disp, H, W)
    for d in range(min(num_disp, W)):  # a loop over candidates, each step vectorised
        if d == 0:
            volume[:, 0] = (left * right).mean(dim=1)
        else:
            volume[:, d, :, d:] = (left[..., d:] * right[..., :-d]).mean(dim=1)
    return volume


def sample_along_rows(features: torch.Tensor, x_src: torch.Tensor) -> torch.Tensor:
    """Sample ``features`` at fractional columns, linearly, zero outside the image.

    Args:
        features: ``(N, C, H, W)``.
        x_src: ``(N, K, H, W)`` source column of each of ``K`` samples per pixel, pixels.

    Returns:
        ``(N, C, K, H, W)``: ``out[n, c, k, y, x] = features[n, c, y, x_src[n, k, y, x]]``.
    """
    N, C, H, W = features.shape
    K = x_src.shape[1]
    x0 = torch.floor(x_src)
    frac = (x_src - x0).unsqueeze(1)  # (N, 1, K, H, W)
    x0 = x0.long()
    src = features.unsqueeze(2).expand(N, C, K, H, W)
    out = 0
    for shift, weight in ((0, 1 - frac), (1, frac)):
        idx = x0 + shift
        inside = ((idx >= 0) & (idx < W)).unsqueeze(1)
        idx = idx.clamp(0, W - 1).unsqueeze(1).expand(N, C, K, H, W)
        out = out + torch.gather(src, 4, idx) * weight * inside
    return out


def correlate_at_disparities(
    left: torch.Tensor, right: torch.Tensor, disparity: torch.Tensor
) -> torch.Tensor:
    """Mean-of-products correlation at per-pixel fractional disparities.

    Args:
        left, right: ``(N, C, H, W)`` features.
        disparity: ``(N, K, H, W)`` ``K`` candidate disparities per left pixel, pixels.

    Returns:
        ``(N, K, H, W)``: ``mean_c left(x) * right(x - disparity_k(x))`` (linear in ``x``).
    """
    _check_features(left, right)
    xs = torch.arange(left.shape[-1], device=left.device, dtype=left.dtype)
    warped = sample_along_rows(right, xs - disparity)  # (N, C, K, H, W)
    return (left.unsqueeze(2) * warped).mean(dim=1)


class Correlation(nn.Module):
    """Correlation of ``"normalized"`` (learnable temperature) or ``"mean"`` kind.

    ``volume(left, right, D)`` gives ``(N, D, H, W)``; ``at(left, right, disparity)`` gives
    ``(N, K, H, W)`` for ``(N, K, H, W)`` candidate disparities.
    """

    def __init__(self, kind: str = "normalized", temperature_init: float = 10.0) -> None:
        super().__init__()
        if kind not in ("normalized", "mean"):
            raise ValueError(f"correlation must be 'normalized' or 'mean', got {kind!r}")
        self.kind = kind
        if kind == "normalized":
            self.log_temperature = nn.Parameter(torch.tensor(math.log(temperature_init)))

    def _prepare(self, left: torch.Tensor, right: torch.Tensor) -> tuple[torch.Tensor, ...]:
        if self.kind == "mean":
            return left, right, 1.0
        C = left.shape[1]
        scale = self.log_temperature.exp() * C  # mean -> sum over channels
        return F.normalize(left, dim=1), F.normalize(right, dim=1), scale

    def volume(self, left: torch.Tensor, right: torch.Tensor, num_disp: int) -> torch.Tensor:
        left, right, scale = self._prepare(left, right)
        return correlation_volume(left, right, num_disp) * scale

    def at(self, left: torch.Tensor, right: torch.Tensor, disparity: torch.Tensor) -> torch.Tensor:
        left, right, scale = self._prepare(left, right)
        return correlate_at_disparities(left, right, disparity) * scale


def soft_argmin(score: torch.Tensor, candidates: torch.Tensor | None = None) -> torch.Tensor:
    """Expected disparity under ``softmax(score)`` over the candidate axis.

    Args:
        score: ``(N, D, H, W)`` matching scores, higher = better (pass ``-cost`` for a cost).
        candidates: ``(N, D, H, W)`` or ``(D,)`` disparity of each candidate; default
            ``0 .. D - 1``.

    Returns:
        ``(N, 1, H, W)`` disparity in the candidates' unit.

    Examples:
        >>> score = torch.full((1, 4, 1, 1), -100.0)
        >>> score[0, 2] = 100.0
        >>> soft_argmin(score).item()
        2.0
    """
    if score.ndim != 4:
        raise ShapeError(f"score must be (N, D, H, W), got {tuple(score.shape)}")
    D = score.shape[1]
    if candidates is None:
        candidates = torch.arange(D, device=score.device, dtype=score.dtype)
    if candidates.ndim == 1:
        candidates = candidates.view(1, D, 1, 1)
    prob = torch.softmax(score, dim=1)
    return (prob * candidates).sum(dim=1, keepdim=True)


def upsample_disparity(disparity: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Bilinearly resize ``(N, 1, h, w)`` disparity to ``size`` and rescale its values.

    Values are multiplied by ``size[1] / w`` so they stay in pixels of the new grid.
    """
    factor = size[1] / disparity.shape[-1]
    if disparity.shape[-2:] == tuple(size):
        return disparity
    up = F.interpolate(disparity, size=size, mode="bilinear", align_corners=False)
    return up * factor
