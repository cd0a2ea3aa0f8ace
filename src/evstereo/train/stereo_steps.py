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
from evstereo.stereo.guidance import Guidance
from evstereo.train.config import GuidanceConfig, SupervisedConfig
from evstereo.train.data import check_no_ground_truth


class StereoCaller(nn.Module):
    """Wraps a :class:`StereoNet` so that each of its passes goes through ``forward``.

    ``forward("pyramid", left, right)`` returns the net's ``StereoOutput.pyramid`` (a tuple of
    ``(N, 1, H, W)``, coarse to fine); ``forward("both", left, right)`` returns
    ``predict_both``'s ``(D^l, D^r)``. Modality keywords pass through.

    Guided training (:meth:`guide`): the hints belong to one pair of input tensors, the step's
    own; a pass on any other pair (the losses' swapped and same-view pairs) runs unguided.
    """

    def __init__(self, net: StereoNet) -> None:
        super().__init__()
        self.net = net
        self._guided: tuple[torch.Tensor, torch.Tensor, tuple[Guidance, Guidance]] | None = None

    def guide(
        self, left: torch.Tensor, right: torch.Tensor, guidance: tuple[Guidance, Guidance] | None
    ) -> None:
        """Guide the passes on exactly these ``left`` and ``right`` tensors by the left and
        right views' hints (None: stop guiding)."""
        self._guided = None if guidance is None else (left, right, guidance)

    def _guidance_of(
        self, left: torch.Tensor, right: torch.Tensor
    ) -> tuple[Guidance, Guidance] | None:
        if self._guided is None:
            return None
        own_left, own_right, guidance = self._guided
        return guidance if left is own_left and right is own_right else None

    def forward(
        self,
        what: str,
        left: torch.Tensor,
        right: torch.Tensor,
        left_modality: str | None = None,
        right_modality: str | None = None,
    ) -> tuple[torch.Tensor, ...]:
        kinds = {"left_modality": left_modality, "right_modality": right_modality}
        guidance = self._guidance_of(left, right)
        if what == "pyramid":
            guide_left = None if guidance is None else guidance[0]
            return tuple(self.net(left, right, **kinds, guidance=guide_left).pyramid)
        if what == "both":
            return self.net.predict_both(left, right, **kinds, guidance=guidance)
        raise ValueError(f"StereoCaller.forward: what must be 'pyramid' or 'both', got {what!r}")


def step_hints(
    batch: dict[str, Any], matcher: Any, config: GuidanceConfig, device: torch.device
) -> tuple[Guidance, Guidance]:
    """The left and right views' :class:`Guidance` of a batch: ``matcher``'s
    (:class:`evstereo.eval.sgbm_stereo.SgbmStereo`, holes NaN) matches of each sample's left
    image against its right voxel window (``batch["left"]`` ``(N, 3 or 1, H, W)``,
    ``batch["right_voxel"]`` ``(N, B, H, W)``)."""
    lefts, rights = [], []
    for image, voxel in zip(batch["left"], batch["right_voxel"], strict=True):
        d_left, d_right = matcher.match_voxel(image.permute(1, 2, 0).cpu().numpy(), voxel)
        lefts.append(torch.from_numpy(d_left))
        rights.append(torch.from_numpy(d_right))
    return tuple(
        Guidance(torch.stack(h)[:, None].to(device), config.strength, config.width)
        for h in (lefts, rights)
    )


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
