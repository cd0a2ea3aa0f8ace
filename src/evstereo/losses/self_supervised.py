"""The combined self-supervised objective, its config and the loss-weight schedule.

    L = l_gd L_gd + l_sm L_sm + l_cc(step) L_cc + l_itn(step) L_itn

The paper's weights are the defaults (1, 0.1, 0.025, 0.005; rho 1; t 2). ``l_cc`` and
``l_itn`` can ramp in linearly after a warm-up on ``L_gd + L_sm`` alone (see
:func:`loss_weights_at`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Literal

import torch
from torch import nn

from evstereo.errors import ConfigError, TrainingError
from evstereo.losses.cross_consistency import CrossPairs, cross_consistency
from evstereo.losses.gradient_consistency import gradient_consistency_multiscale
from evstereo.losses.internal import InternalPairs, internal_loss
from evstereo.losses.smoothness import edge_aware_smoothness


@dataclasses.dataclass(frozen=True)
class LossConfig:
    """Hyper-parameters of the self-supervised objective (YAML-loadable, strict).

    Attributes:
        weight_gd, weight_sm, weight_cc, weight_itn: lambda of each term (paper: 1, 0.1,
            0.025, 0.005).
        rho: scale of the event modality's gradient in L_gd (1 synthetic, 1.5 real).
        threshold_px: left-right check threshold ``t`` of the occlusion masks.
        scales: L_gd downsampling factors; ``(1,)`` is the paper's single scale, ``(1, 2, 4)``
            widens its reach.
        gradient_form: ``"magnitude"`` (authors' code) or ``"direction"`` (dx, dy apart).
        smoothness_normalisation: ``"mean"`` (d / mean d) or ``"raw"`` disparity in L_sm.
        use_occlusion_mask: mask occluded pixels in L_gd, L_cc and L_itn.
        mirror_cross_pairs: mirror the modality-swapped pair so the intensity image comes first.
        ramp_start_step: step at which l_cc and l_itn start to ramp in from 0.
        ramp_steps: steps over which they reach their full value (0: switch on at once).
        ssim_window, ssim_sigma: SSIM Gaussian window size and width (px).
    """

    weight_gd: float = 1.0
    weight_sm: float = 0.1
    weight_cc: float = 0.025
    weight_itn: float = 0.005
    rho: float = 1.0
    threshold_px: float = 2.0
    scales: tuple[int, ...] = (1,)
    gradient_form: Literal["magnitude", "direction"] = "magnitude"
    smoothness_normalisation: Literal["mean", "raw"] = "mean"
    use_occlusion_mask: bool = True
    mirror_cross_pairs: bool = True
    ramp_start_step: int = 0
    ramp_steps: int = 0
    ssim_window: int = 11
    ssim_sigma: float = 1.5

    def __post_init__(self) -> None:
        for name in ("weight_gd", "weight_sm", "weight_cc", "weight_itn"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"loss {name} must be >= 0, got {getattr(self, name)}")
        if not self.rho > 0:
            raise ConfigError(f"loss rho must be > 0, got {self.rho}")
        if not self.threshold_px > 0:
            raise ConfigError(f"loss threshold_px must be > 0, got {self.threshold_px}")
        if not self.scales or any(int(s) != s or s < 1 for s in self.scales):
            raise ConfigError(f"loss scales must be positive integers, got {self.scales}")
        if self.gradient_form not in ("magnitude", "direction"):
            raise ConfigError(
                f"loss gradient_form must be 'magnitude' or 'direction', got {self.gradient_form!r}"
            )
        if self.smoothness_normalisation not in ("mean", "raw"):
            raise ConfigError(
                "loss smoothness_normalisation must be 'mean' or 'raw', got "
                f"{self.smoothness_normalisation!r}"
            )
        if self.ramp_start_step < 0 or self.ramp_steps < 0:
            raise ConfigError(
                f"loss ramp_start_step and ramp_steps must be >= 0, got {self.ramp_start_step} "
                f"and {self.ramp_steps}"
            )
        if self.ssim_window < 1 or self.ssim_window % 2 == 0:
            raise ConfigError(f"loss ssim_window must be odd and positive, got {self.ssim_window}")
        if not self.ssim_sigma > 0:
            raise ConfigError(f"loss ssim_sigma must be > 0, got {self.ssim_sigma}")


@dataclasses.dataclass(frozen=True)
class LossWeights:
    """The four lambdas in force at one step."""

    gd: float
    sm: float
    cc: float
    itn: float


def loss_weights_at(step: int, config: LossConfig) -> LossWeights:
    """The loss weights at training ``step`` (0-based).

    ``l_gd`` and ``l_sm`` are constant; ``l_cc`` and ``l_itn`` are multiplied by

        r(step) = clip((step - ramp_start_step) / ramp_steps, 0, 1)

    (with ``ramp_steps = 0``: 0 before ``ramp_start_step``, 1 from it on). The defaults
    (0, 0) give the paper's constant weights.

    Examples:
        >>> cfg = LossConfig(ramp_start_step=100, ramp_steps=200)
        >>> [loss_weights_at(s, cfg).cc for s in (0, 100, 200, 300, 1000)]
        [0.0, 0.0, 0.0125, 0.025, 0.025]
    """
    if step < 0:
        raise ConfigError(f"step must be >= 0, got {step}")
    start, length = config.ramp_start_step, config.ramp_steps
    if length == 0:
        ramp = 1.0 if step >= start else 0.0
    else:
        ramp = min(1.0, max(0.0, (step - start) / length))
    return LossWeights(
        gd=config.weight_gd,
        sm=config.weight_sm,
        cc=config.weight_cc * ramp,
        itn=config.weight_itn * ramp,
    )


class SelfSupervisedLoss(nn.Module):
    """L = l_gd L_gd + l_sm L_sm + l_cc L_cc + l_itn L_itn; stores a :class:`LossConfig`.

    ``L_gd`` is :func:`gradient_consistency_multiscale` at ``config.scales`` over both views;
    ``L_sm`` the mean over both views of :func:`edge_aware_smoothness` (``D^l`` against
    ``I^l``, ``D^r`` against ``I^r``); ``L_cc`` :func:`cross_consistency` on the net's
    outputs for :func:`make_cross_pairs`; ``L_itn`` :func:`internal_loss` on its outputs for
    :func:`make_internal_pairs`. A term whose weight is 0 at ``step`` may be left out (its
    value is reported as 0); :meth:`needs_cross` and :meth:`needs_internal` tell the
    trainer whether to spend the extra forward passes.

    ``forward`` returns a dict of scalar tensors: ``gd``, ``sm``, ``cc``, ``itn`` (the
    unweighted terms) and ``total`` (the weighted sum, the one to back-propagate).

    Raises:
        TrainingError: a term with a non-zero weight at ``step`` whose inputs are missing.

    Examples:
        >>> loss = SelfSupervisedLoss(LossConfig(weight_cc=0.0, weight_itn=0.0))
        >>> img, d = torch.rand(1, 1, 16, 16), torch.ones(1, 1, 16, 16)
        >>> sorted(loss(img, img, d, d))
        ['cc', 'gd', 'itn', 'sm', 'total']
    """

    def __init__(self, config: LossConfig | None = None) -> None:
        super().__init__()
        self.config = config if config is not None else LossConfig()

    def weights_at(self, step: int) -> LossWeights:
        return loss_weights_at(step, self.config)

    def needs_cross(self, step: int) -> bool:
        return self.weights_at(step).cc > 0

    def needs_internal(self, step: int) -> bool:
        return self.weights_at(step).itn > 0

    def forward(
        self,
        left: torch.Tensor,
        right: torch.Tensor,
        disparity_left: torch.Tensor,
        disparity_right: torch.Tensor,
        *,
        step: int = 0,
        cross_pairs: CrossPairs | None = None,
        cross_disparities: Sequence[torch.Tensor] | None = None,
        internal_pairs: InternalPairs | None = None,
        internal_left: Sequence[torch.Tensor] | None = None,
        internal_right: Sequence[torch.Tensor] | None = None,
    ) -> dict[str, torch.Tensor]:
        """Evaluate the objective.

        Args:
            left: ``(N, C, H, W)`` I^l; right: ``(N, C', H, W)`` I^r.
            disparity_left, disparity_right: ``(N, 1, H, W)`` ``net(I^l, I^r)`` in pixels.
            step: training step, for the weight schedule.
            cross_pairs: the :class:`CrossPairs` built from these disparities.
            cross_disparities: ``(D'_1, D'_2) = net(cross_pairs.left_input,
                cross_pairs.right_input)``.
            internal_pairs: the :class:`InternalPairs` (for the masks; optional).
            internal_left: net outputs on ``(left_intensity, left_other)``.
            internal_right: net outputs on ``(right_intensity, right_other)``.

        Returns:
            ``{"gd", "sm", "cc", "itn", "total"}`` scalar tensors.
        """
        cfg = self.config
        w = self.weights_at(step)
        zero = disparity_left.new_zeros(())
        gd = gradient_consistency_multiscale(
            left,
            right,
            disparity_left,
            disparity_right,
            scales=cfg.scales,
            rho=cfg.rho,
            threshold_px=cfg.threshold_px,
            gradient_form=cfg.gradient_form,
            use_occlusion_mask=cfg.use_occlusion_mask,
            window=cfg.ssim_window,
            sigma=cfg.ssim_sigma,
        )
        norm = cfg.smoothness_normalisation
        sm = 0.5 * (
            edge_aware_smoothness(disparity_left, left, normalisation=norm)
            + edge_aware_smoothness(disparity_right, right, normalisation=norm)
        )
        cc = zero
        if cross_disparities is not None:
            if cross_pairs is None:
                raise TrainingError("cross_disparities were given without their cross_pairs")
            first, second = cross_disparities
            cc = cross_consistency(
                disparity_left,
                disparity_right,
                first,
                second,
                mask_left=cross_pairs.mask_left,
                mask_right=cross_pairs.mask_right,
                mirrored=cross_pairs.mirrored,
            )
        elif w.cc > 0:
            raise TrainingError(
                f"lambda_cc is {w.cc:g} at step {step} but no cross_disparities were given: run "
                "the net on make_cross_pairs(...) or set weight_cc to 0"
            )
        itn = zero
        outputs = list(internal_left or []) + list(internal_right or [])
        if outputs:
            masks = None
            if internal_pairs is not None:
                masks = [internal_pairs.mask_left] * len(internal_left or []) + [
                    internal_pairs.mask_right
                ] * len(internal_right or [])
            itn = internal_loss(outputs, masks)
        elif w.itn > 0:
            raise TrainingError(
                f"lambda_itn is {w.itn:g} at step {step} but no internal disparities were "
                "given: run the net on make_internal_pairs(...) or set weight_itn to 0"
            )
        total = w.gd * gd + w.sm * sm + w.cc * cc + w.itn * itn
        return {"gd": gd, "sm": sm, "cc": cc, "itn": itn, "total": total}
