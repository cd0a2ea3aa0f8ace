"""One training step of each mode: the inputs, the forward passes and the loss terms.

* Supervised: the multi-scale smooth-L1 loss of the net's whole pyramid against
  ``disparity_left``, over valid ground-truth pixels only.
* Self-supervised: ``D^l, D^r`` by :meth:`StereoNet.predict_both` on (left, right modality);
  ``L_gd`` (with the occlusion mask) and ``L_sm`` always; ``L_cc`` (two passes on the
  modality-swapped pair) and ``L_itn`` (one pass on each same-view pair) only while their
  scheduled weight is above 0. It never reads ground truth.

The step's ``(left, right)`` inputs come from the front end :class:`evstereo.inputs.RightInput`.
The net is called through :class:`StereoCaller`, a thin module whose ``forward`` dispatches to
the net's ``forward`` or ``predict_both``, so that DistributedDataParallel sees every pass.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from evstereo.errors import TrainingError
from evstereo.losses import SelfSupervisedLoss, supervised_loss
from evstereo.stereo import StereoNet
from evstereo.train.config import SupervisedConfig
from evstereo.train.data import check_no_ground_truth


class StereoCaller(nn.Module):
    """Wraps a :class:`StereoNet` so that each of its passes goes through ``forward``.

    ``forward("pyramid", left, right)`` returns the net's ``StereoOutput.pyramid`` (a tuple of
    ``(N, 1, H, W)``, coarse to fine); ``forward("both", left, right)`` returns
    ``predict_both``'s ``(D^l, D^r)``. Modality keywords pass through.
    """

    def __init__(self, net: StereoNet) -> None:
        super().__init__()
        self.net = net

    def forward(
        self,
        what: str,
        left: torch.Tensor,
        right: torch.Tensor,
        left_modality: str | None = None,
        right_modality: str | None = None,
    ) -> tuple[torch.Tensor, ...]:
        kinds = {"left_modality": left_modality, "right_modality": right_modality}
        if what == "pyramid":
            return tuple(self.net(left, right, **kinds).pyramid)
        if what == "both":
            return self.net.predict_both(left, right, **kinds)
        raise ValueError(f"StereoCaller.forward: what must be 'pyramid' or 'both', got {what!r}")


def supervised_step(
    net: nn.Module,
    left: torch.Tensor,
    right: torch.Tensor,
    batch: dict[str, Any],
    config: SupervisedConfig,
    *,
    max_disp_px: float,
) -> dict[str, torch.Tensor]:
    """Loss terms of one supervised step: ``{"supervised", "total"}`` (scalar tensors).

    Args:
        net: a :class:`StereoCaller` (or DDP around one).
        left, right: ``(N, C, H, W)`` inputs.
        batch: holds ``disparity_left`` ``(N, 1, H, W)`` in pixels, NaN invalid.
        config: pyramid weights and smooth-L1 beta.
        max_disp_px: ground truth at or above the net's range is left out.
    """
    if "disparity_left" not in batch:
        raise TrainingError("supervised training needs 'disparity_left' in the batch")
    gt = batch["disparity_left"].to(left.device, torch.float32, non_blocking=True)
    pyramid = net("pyramid", left, right)
    loss = supervised_loss(
        list(pyramid),
        gt,
        weights=config.pyramid_weights,
        max_disp_px=max_disp_px,
        beta=config.beta,
    )
    return {"supervised": loss, "total": loss}


def self_supervised_step(
    net: nn.Module,
    left: torch.Tensor,
    right: torch.Tensor,
    batch: dict[str, Any],
    loss: SelfSupervisedLoss,
    *,
    step: int,
    left_kind: str,
    right_kind: str,
    loss_right: torch.Tensor | None = None,
    capture: dict[str, torch.Tensor] | None = None,
) -> dict[str, torch.Tensor]:
    """Loss terms of one self-supervised step: ``{"gd", "sm", "cc", "itn", "total"}``.

    The loss runs the passes (:meth:`SelfSupervisedLoss.forward`, given the net): 2
    (``predict_both``) + 2 when ``lambda_cc(step) > 0`` + 2 when ``lambda_itn(step) > 0``.

    Args:
        net: a :class:`StereoCaller` (or DDP around one).
        left: ``(N, C_l, H, W)`` I^l; right: ``(N, C_r, H, W)`` the right event modality.
        batch: the batch (checked to hold no ground truth).
        loss: the objective and its schedule.
        step: the 0-based step (for the weight schedule).
        left_kind, right_kind: the modality kinds of ``left`` and ``right``.
        loss_right: the right image of L_gd and L_sm when it is not ``right`` (the
            ``data.loss_recon`` reconstruction), or None.
        capture: receives the pass's ``disparity_left`` and ``disparity_right``
            (:meth:`SelfSupervisedLoss.forward`), or None.

    Raises:
        TrainingError: the batch holds a ground-truth key.
    """
    check_no_ground_truth(batch)
    return loss(
        net,
        left,
        right,
        step=step,
        left_kind=left_kind,
        right_kind=right_kind,
        loss_right=loss_right,
        capture=capture,
    )


def forward_passes(loss: SelfSupervisedLoss, step: int) -> int:
    """How many net passes :func:`self_supervised_step` makes at ``step``."""
    return loss.passes(step)
