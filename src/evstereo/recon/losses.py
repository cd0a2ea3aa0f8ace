"""Losses for training the reconstruction nets: L1, SSIM and a temporal consistency term.

Pure functions of tensors; every image is ``(N, 1, H, W)`` (or ``(N, C, H, W)``) float in
[0, 1], sequences are ``(N, T, C, H, W)``.

E2VID trained with LPIPS, whose pre-trained feature net cannot be downloaded here; SSIM with
an 11x11 Gaussian window (sigma 1.5, ``c1 = 0.01**2``, ``c2 = 0.03**2``, the stereo paper's
settings; the project's :func:`evstereo.losses.ssim.ssim`) stands in for it. The temporal
term is warp-free: it compares the predicted change between consecutive frames with the
ground-truth change, ``|(I_t - I_{t-1}) - (G_t - G_{t-1})|``, so it needs no optical flow and
penalises flicker that the ground truth lacks.
"""

from __future__ import annotations

import torch  # noqa: F401  (the doctests use it)
from torch import Tensor

from evstereo.errors import ShapeError
from evstereo.losses.ssim import ssim


def _check_pair(pred: Tensor, target: Tensor, ndim: int, what: str) -> None:
    if pred.ndim != ndim or pred.shape != target.shape:
        raise ShapeError(
            f"{what}: pred and target must both be {ndim}-D with one shape, got "
            f"{tuple(pred.shape)} and {tuple(target.shape)}"
        )


def l1_loss(pred: Tensor, target: Tensor, mask: Tensor | None = None) -> Tensor:
    """Mean absolute difference, over the pixels where ``mask`` is true (all when None).

    Args:
        pred, target: ``(N, C, H, W)``.
        mask: ``(N, 1, H, W)`` or ``(N, C, H, W)`` boolean, or None.

    Returns:
        A scalar tensor (0 when the mask is empty).

    Examples:
        >>> l1_loss(torch.zeros(1, 1, 2, 2), torch.ones(1, 1, 2, 2)).item()
        1.0
    """
    _check_pair(pred, target, 4, "l1_loss")
    diff = (pred - target).abs()
    if mask is None:
        return diff.mean()
    mask = mask.expand_as(diff).to(diff.dtype)
    return (diff * mask).sum() / mask.sum().clamp_min(1.0)


def ssim_loss(pred: Tensor, target: Tensor) -> Tensor:
    """``(1 - mean SSIM) / 2``, in [0, 1], with :func:`evstereo.losses.ssim.ssim` (11x11
    Gaussian window, sigma 1.5, replicate borders).

    Args:
        pred, target: ``(N, C, H, W)``.

    Returns:
        A scalar tensor; 0 when the images are equal.

    Examples:
        >>> x = torch.rand(1, 1, 16, 16)
        >>> ssim_loss(x, x).abs().item() < 1e-6
        True
    """
    _check_pair(pred, target, 4, "ssim_loss")
    return (1.0 - ssim(pred, target).mean()) / 2.0


def temporal_consistency_loss(pred_seq: Tensor, target_seq: Tensor) -> Tensor:
    """Mean ``|(I_t - I_{t-1}) - (G_t - G_{t-1})|`` over ``t = 1 .. T-1`` (warp-free).

    Args:
        pred_seq: ``(N, T, C, H, W)`` predicted frames, ``T >= 2``.
        target_seq: ``(N, T, C, H, W)`` ground-truth frames.

    Returns:
        A scalar tensor; 0 when the prediction differs from the ground truth by a constant
        in time.

    Examples:
        >>> g = torch.rand(1, 3, 1, 4, 4)
        >>> temporal_consistency_loss(g + 0.1, g).item() < 1e-6
        True
    """
    _check_pair(pred_seq, target_seq, 5, "temporal_consistency_loss")
    if pred_seq.shape[1] < 2:
        raise ShapeError(
            f"temporal_consistency_loss needs T >= 2 frames, got shape {tuple(pred_seq.shape)}"
        )
    pred_change = pred_seq[:, 1:] - pred_seq[:, :-1]
    target_change = target_seq[:, 1:] - target_seq[:, :-1]
    return (pred_change - target_change).abs().mean()


def reconstruction_loss(
    pred_seq: Tensor,
    target_seq: Tensor,
    *,
    l1_weight: float = 1.0,
    ssim_weight: float = 1.0,
    temporal_weight: float = 0.5,
) -> dict[str, Tensor]:
    """The weighted sum of the three terms over a sequence, with each term.

    Args:
        pred_seq, target_seq: ``(N, T, C, H, W)``; the temporal term needs ``T >= 2`` and is
            0 for ``T = 1``.
        l1_weight, ssim_weight, temporal_weight: the terms' weights.

    Returns:
        ``{"total", "l1", "ssim", "temporal"}`` scalar tensors.
    """
    _check_pair(pred_seq, target_seq, 5, "reconstruction_loss")
    n, t, c, h, w = pred_seq.shape
    flat_pred = pred_seq.reshape(n * t, c, h, w)
    flat_target = target_seq.reshape(n * t, c, h, w)
    terms = {
        "l1": l1_loss(flat_pred, flat_target),
        "ssim": ssim_loss(flat_pred, flat_target),
        "temporal": (
            temporal_consistency_loss(pred_seq, target_seq) if t >= 2 else pred_seq.new_zeros(())
        ),
    }
    terms["total"] = (
        l1_weight * terms["l1"] + ssim_weight * terms["ssim"] + temporal_weight * terms["temporal"]
    )
    return terms
