"""One training step of each mode: the inputs, the forward passes and the loss terms.

* Supervised: the multi-scale smooth-L1 loss of the net's whole pyramid against
  ``disparity_left``, over valid ground-truth pixels only.
* Self-supervised: ``D^l, D^r`` by :meth:`StereoNet.predict_both` on (left, right modality);
  ``L_gd`` (with the occlusion mask) and ``L_sm`` always; ``L_cc`` (two passes on the
  modality-swapped pair) and ``L_itn`` (one pass on each same-view pair) only while their
  scheduled weight is above 0. It never reads ground truth.

The net is called through :class:`StereoCaller`, a thin module whose ``forward`` dispatches to
the net's ``forward`` or ``predict_both``, so that DistributedDataParallel sees every pass.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from evstereo.data.synthetic import HISTORY_KEY
from evstereo.errors import TrainingError
from evstereo.losses import (
    SelfSupervisedLoss,
    make_cross_pairs,
    make_internal_pairs,
    supervised_loss,
)
from evstereo.stereo import StereoNet
from evstereo.train.config import DataConfig, SupervisedConfig
from evstereo.train.data import check_no_ground_truth, right_key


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


class RightInput:
    """Turns a batch into the net's ``(left, right)`` inputs on a device.

    ``gray`` and ``voxel`` pass the sample's tensor through; ``recon`` runs the reconstruction
    net from a zero state on the voxel grid of each sample, after the ``data.recon_history``
    windows before it when the batch holds them. A frozen reconstructor runs without gradients;
    with ``data.recon_trainable`` its net (:attr:`trainable`) runs with them, so the losses
    reach its weights through every window.

    Args:
        data: the data config.
        device: where the inputs go (and the reconstructor runs).

    Raises:
        WeightsError: ``recon`` with ``recon_pretrained`` and no shipped weights (from
            :func:`evstereo.recon.build`).
    """

    def __init__(self, data: DataConfig, device: torch.device) -> None:
        self.kind = data.right_input
        self.key = right_key(data.right_input)
        self.device = device
        self.reconstructor = None
        self.trainable: nn.Module | None = None
        self.window_us = float(data.window_ms) * 1e3
        if self.kind == "recon":
            from evstereo.recon import build

            self.reconstructor = build(
                data.recon,
                pretrained=data.recon_pretrained,
                device=device,
                weights=data.recon_weights,
            )
            if data.recon_trainable:
                self.trainable = self.reconstructor.net.train()

    def train(self, mode: bool = True) -> None:
        """Put a trainable reconstructor in training (or evaluation) mode."""
        if self.trainable is not None:
            self.trainable.train(mode)

    def __call__(self, batch: dict[str, Any]) -> tuple[torch.Tensor, torch.Tensor]:
        """``left`` ``(N, C_l, H, W)`` and ``right`` ``(N, C_r, H, W)``, float32 on the device."""
        left = batch["left"].to(self.device, torch.float32, non_blocking=True)
        right = batch[self.key].to(self.device, torch.float32, non_blocking=True)
        if self.reconstructor is not None:
            windows = right[:, None]
            if HISTORY_KEY in batch:
                history = batch[HISTORY_KEY].to(self.device, torch.float32, non_blocking=True)
                windows = torch.cat([history, windows], dim=1)
            if self.trainable is not None and torch.is_grad_enabled():
                state = None
                for k in range(windows.shape[1]):
                    right, state = self.trainable(windows[:, k], state)
            else:
                right = self.reconstructor.run_windows(windows, duration_us=self.window_us)
            right = right.to(self.device, torch.float32)
        return left, right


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
) -> dict[str, torch.Tensor]:
    """Loss terms of one self-supervised step: ``{"gd", "sm", "cc", "itn", "total"}``.

    Forward passes: 2 (``predict_both``) + 2 when ``lambda_cc(step) > 0`` + 2 when
    ``lambda_itn(step) > 0``.

    Args:
        net: a :class:`StereoCaller` (or DDP around one).
        left: ``(N, C_l, H, W)`` I^l; right: ``(N, C_r, H, W)`` the right event modality.
        batch: the batch (checked to hold no ground truth).
        loss: the objective and its schedule.
        step: the 0-based step (for the weight schedule).
        left_kind, right_kind: the modality kinds of ``left`` and ``right``.

    Raises:
        TrainingError: the batch holds a ground-truth key.
    """
    check_no_ground_truth(batch)
    cfg = loss.config
    d_left, d_right = net("both", left, right)
    extra: dict[str, Any] = {}
    if loss.needs_cross(step):
        pairs = make_cross_pairs(
            left,
            right,
            d_left,
            d_right,
            threshold_px=cfg.threshold_px,
            mirror=cfg.mirror_cross_pairs,
            use_occlusion_mask=cfg.use_occlusion_mask,
        )
        # mirrored: the intensity image comes first; otherwise the event modality does
        first, second = (left_kind, right_kind) if pairs.mirrored else (right_kind, left_kind)
        extra["cross_pairs"] = pairs
        extra["cross_disparities"] = net("both", pairs.left_input, pairs.right_input, first, second)
    if loss.needs_internal(step):
        pairs = make_internal_pairs(
            left,
            right,
            d_left,
            d_right,
            threshold_px=cfg.threshold_px,
            use_occlusion_mask=cfg.use_occlusion_mask,
        )
        extra["internal_pairs"] = pairs
        extra["internal_left"] = [net("pyramid", pairs.left_intensity, pairs.left_other)[-1]]
        extra["internal_right"] = [net("pyramid", pairs.right_intensity, pairs.right_other)[-1]]
    return loss(left, right, d_left, d_right, step=step, **extra)


def forward_passes(loss: SelfSupervisedLoss, step: int) -> int:
    """How many net passes :func:`self_supervised_step` makes at ``step``."""
    return 2 + 2 * loss.needs_cross(step) + 2 * loss.needs_internal(step)
