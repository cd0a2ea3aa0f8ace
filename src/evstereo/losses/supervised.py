"""Supervised disparity loss for pre-training: multi-scale smooth L1 over valid ground truth."""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.errors import ConfigError, ShapeError
from evstereo.losses._checks import check_disparity, check_mask, masked_mean


def valid_disparity_mask(
    gt: torch.Tensor, max_disp_px: float | None = None, *, zero_is_invalid: bool = True
) -> torch.Tensor:
    """Bool mask of usable ground truth: finite, ``> 0`` (unless told otherwise), ``< max_disp_px``.

    Args:
        gt: any-shape float tensor of ground-truth disparity in pixels.
        max_disp_px: exclusive upper bound, or ``None``.
        zero_is_invalid: treat ``gt == 0`` as missing (the DSEC PNG convention).

    Returns:
        Bool tensor of ``gt``'s shape.
    """
    valid = torch.isfinite(gt)
    valid &= (gt > 0) if zero_is_invalid else (gt >= 0)
    if max_disp_px is not None:
        valid &= gt < max_disp_px
    return valid


def supervised_loss(
    predictions: torch.Tensor | Sequence[torch.Tensor],
    gt: torch.Tensor,
    valid: torch.Tensor | None = None,
    *,
    weights: Sequence[float] | None = None,
    max_disp_px: float | None = None,
    beta: float = 1.0,
) -> torch.Tensor:
    """Multi-scale smooth L1 against ground truth, over valid pixels only.

        L = sum_s w_s * mean_{x in V} smoothL1_beta(up(D_s)(x) - D_gt(x))

    with ``smoothL1_beta(e) = 0.5 e^2 / beta`` for ``|e| < beta`` and ``|e| - 0.5 beta``
    otherwise, ``V`` the valid ground truth (``valid`` AND finite, or finite and ``> 0`` and
    ``< max_disp_px`` when ``valid`` is ``None``), and ``up(D_s)`` a prediction at a lower
    resolution resized bilinearly to the ground truth's grid and multiplied by the width
    ratio (disparity is in pixels of its own grid). The mean is pixel-weighted over the batch.

    Args:
        predictions: one ``(N, 1, h, w)`` tensor, or a sequence of them (coarse to fine or any
            order), in pixels of their own grids.
        gt: ``(N, 1, H, W)`` ground-truth disparity in pixels; NaN or 0 where missing.
        valid: optional ``(N, 1, H, W)`` bool mask of usable ground truth.
        weights: one weight per prediction (default 1 each).
        max_disp_px: drop ground truth at or above this disparity (only when ``valid`` is None).
        beta: smooth L1 transition in pixels.

    Returns:
        Scalar tensor.

    Examples:
        >>> gt = torch.tensor([[[[1.0, 2.0, float("nan")]]]])
        >>> supervised_loss(torch.tensor([[[[1.0, 4.0, 9.0]]]]), gt).item()
        0.75
    """
    preds = [predictions] if isinstance(predictions, torch.Tensor) else list(predictions)
    if not preds:
        raise ShapeError("supervised_loss needs at least one prediction, got none")
    weights = (1.0,) * len(preds) if weights is None else tuple(weights)
    if len(weights) != len(preds):
        raise ConfigError(
            f"supervised_loss got {len(preds)} predictions but {len(weights)} weights"
        )
    check_disparity(gt, "gt")
    if valid is None:
        valid = valid_disparity_mask(gt, max_disp_px)
    else:
        check_mask(valid, gt, "valid")
        valid = valid.bool() & torch.isfinite(gt)
    target = torch.where(valid, gt, torch.zeros_like(gt))
    H, W = gt.shape[-2:]
    total = gt.new_zeros(())
    for k, (pred, w) in enumerate(zip(preds, weights, strict=True)):
        check_disparity(pred, f"predictions[{k}]")
        if pred.shape[0] != gt.shape[0]:
            raise ShapeError(
                f"predictions[{k}] {tuple(pred.shape)} and gt {tuple(gt.shape)} differ in N"
            )
        if pred.shape[-2:] != (H, W):
            scale = W / pred.shape[-1]
            pred = F.interpolate(pred, size=(H, W), mode="bilinear", align_corners=False) * scale
        error = F.smooth_l1_loss(pred, target, reduction="none", beta=beta)
        total = total + w * masked_mean(error, valid)
    return total


class SupervisedLoss(nn.Module):
    """Module form of :func:`supervised_loss`; stores the scale weights and bounds.

    Examples:
        >>> SupervisedLoss(weights=(0.5, 1.0))([torch.ones(1, 1, 2, 2)] * 2, torch.ones(1, 1, 4, 4) * 2).item()
        0.0
    """

    def __init__(
        self,
        *,
        weights: Sequence[float] | None = None,
        max_disp_px: float | None = None,
        beta: float = 1.0,
    ) -> None:
        super().__init__()
        self.weights = None if weights is None else tuple(weights)
        self.max_disp_px, self.beta = max_disp_px, beta

    def forward(
        self,
        predictions: torch.Tensor | Sequence[torch.Tensor],
        gt: torch.Tensor,
        valid: torch.Tensor | None = None,
    ) -> torch.Tensor:
        return supervised_loss(
            predictions,
            gt,
            valid,
            weights=self.weights,
            max_disp_px=self.max_disp_px,
            beta=self.beta,
        )
