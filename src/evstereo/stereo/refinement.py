"""Disparity refinement: a small residual net on the upsampled disparity, guided by the left view.

AANet and DeepPruner refine with the left image and the photometric error of the warped right
image; across modalities that error says little, so the guide here is the left branch's
full-resolution stem features (common width whatever the left modality), average-pooled to the
stage's scale.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.stereo.cost import upsample_disparity
from evstereo.stereo.features import ResidualBlock, conv_bn_relu


class RefinementStage(nn.Module):
    """One stage: ``(N, 1, h, w)`` disparity -> ``(N, 1, H / scale, W / scale)`` disparity.

    Args:
        guide_width: channels of the full-resolution guide.
        width: channels of the stage.
        scale: the output scale (1 = full resolution).
        max_disp_px: full-resolution range, used to normalise the disparity input.
        dilations: dilations of the residual blocks.
    """

    def __init__(
        self,
        *,
        guide_width: int,
        width: int,
        scale: int,
        max_disp_px: int,
        dilations: tuple[int, ...] = (1, 2, 4, 1),
    ) -> None:
        super().__init__()
        self.scale = scale
        self.norm = scale / max_disp_px
        self.head = conv_bn_relu(1 + guide_width, width)
        self.blocks = nn.Sequential(*(ResidualBlock(width, dilation=d) for d in dilations))
        self.out = nn.Conv2d(width, 1, 3, padding=1)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, disparity: torch.Tensor, guide_full: torch.Tensor) -> torch.Tensor:
        """``guide_full``: ``(N, G, H, W)`` full-resolution guide features."""
        guide = F.avg_pool2d(guide_full, self.scale) if self.scale > 1 else guide_full
        disparity = upsample_disparity(disparity, guide.shape[-2:])
        x = self.head(torch.cat((disparity * self.norm, guide), dim=1))
        residual = self.out(self.blocks(x)) / self.norm
        return F.relu(disparity + residual)


class Refinement(nn.Module):
    """The stages of ``config.refinement_scales`` in order; returns every stage's output."""

    def __init__(
        self, *, guide_width: int, width: int, scales: tuple[int, ...], max_disp_px: int
    ) -> None:
        super().__init__()
        self.stages = nn.ModuleList(
            RefinementStage(guide_width=guide_width, width=width, scale=s, max_disp_px=max_disp_px)
            for s in scales
        )

    def forward(self, disparity: torch.Tensor, guide_full: torch.Tensor) -> list[torch.Tensor]:
        outputs = []
        for stage in self.stages:
            disparity = stage(disparity, guide_full)
            outputs.append(disparity)
        return outputs
