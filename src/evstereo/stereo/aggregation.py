"""AANet-style adaptive cost aggregation: deformable intra-scale blocks, cross-scale fusion.

Cost volumes are treated as 2-D maps whose channels are the disparity candidates: scale ``i``
holds ``(N, D_i, H_i, W_i)``. One :class:`AdaptiveAggregation` module aggregates each scale with
residual blocks (deformable ones with learned offsets and modulation masks, sampled by
torchvision's kernel, :func:`evstereo.stereo.deform.deform_conv2d`) and then fuses the scales: every output scale sums all inputs,
brought to its resolution and candidate count (strided convs going coarser, 1x1 conv and
bilinear up-sampling going finer).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.stereo.deform import deform_conv2d
from evstereo.stereo.features import ResidualBlock, conv_bn_relu


class DeformableConv2d(nn.Module):
    """Modulated deformable 3x3 convolution whose offsets and masks a plain conv predicts.

    ``(N, C_in, H, W) -> (N, C_out, H, W)``. Offsets start at zero (a regular dilated conv)
    and masks at 0.5. ``groups`` deformable groups when ``C_in`` divides by it, else 1.
    """

    def __init__(
        self, c_in: int, c_out: int, *, kernel: int = 3, dilation: int = 2, groups: int = 2
    ) -> None:
        super().__init__()
        self.groups = groups if c_in % groups == 0 else 1
        self.kernel = kernel
        self.dilation = dilation
        self.weight = nn.Parameter(torch.empty(c_out, c_in, kernel, kernel))
        nn.init.kaiming_uniform_(self.weight, a=math.sqrt(5))
        n = self.groups * kernel * kernel
        self.offset_mask = nn.Conv2d(c_in, 3 * n, 3, padding=1)
        nn.init.zeros_(self.offset_mask.weight)
        nn.init.zeros_(self.offset_mask.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n = self.groups * self.kernel * self.kernel
        om = self.offset_mask(x)
        offset, mask = om[:, : 2 * n], torch.sigmoid(om[:, 2 * n :])
        pad = self.dilation * (self.kernel - 1) // 2
        return deform_conv2d(x, offset, self.weight, mask=mask, padding=pad, dilation=self.dilation)


class DeformableBlock(nn.Module):
    """Residual block: conv3x3-BN-ReLU, deformable conv3x3-BN, identity shortcut."""

    def __init__(self, channels: int, *, dilation: int = 2, groups: int = 2) -> None:
        super().__init__()
        self.conv = conv_bn_relu(channels, channels)
        self.deform = DeformableConv2d(channels, channels, dilation=dilation, groups=groups)
        self.bn = nn.BatchNorm2d(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(x + self.bn(self.deform(self.conv(x))))


def _to_coarser(c_in: int, c_out: int, steps: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for k in range(steps):
        last = k == steps - 1
        layers.append(conv_bn_relu(c_in, c_out if last else c_in, stride=2, relu=not last))
    return nn.Sequential(*layers)


class AdaptiveAggregation(nn.Module):
    """Intra-scale aggregation then cross-scale fusion of per-scale cost volumes.

    Args:
        channels: ``D_i`` of each scale, finest first.
        blocks: intra-scale residual blocks per scale.
        deformable: use deformable blocks.
        dilation, groups: of the deformable convs.
        relu_out: end with a ReLU (off for the last module, whose outputs are scores).

    ``forward(list of (N, D_i, H_i, W_i)) -> list of the same shapes``.
    """

    def __init__(
        self,
        channels: tuple[int, ...],
        *,
        blocks: int = 1,
        deformable: bool = False,
        dilation: int = 2,
        groups: int = 2,
        relu_out: bool = True,
    ) -> None:
        super().__init__()
        self.relu_out = relu_out

        def block(c: int) -> nn.Module:
            if deformable:
                return DeformableBlock(c, dilation=dilation, groups=groups)
            return ResidualBlock(c)

        self.intra = nn.ModuleList(
            nn.Sequential(*(block(c) for _ in range(blocks))) for c in channels
        )
        self.fuse = nn.ModuleList()
        for i, c_out in enumerate(channels):
            row = nn.ModuleList()
            for j, c_in in enumerate(channels):
                if j == i:
                    row.append(nn.Identity())
                elif j > i:  # coarser input: 1x1 conv, up-sampled in forward
                    row.append(conv_bn_relu(c_in, c_out, kernel=1, relu=False))
                else:  # finer input: strided convs
                    row.append(_to_coarser(c_in, c_out, i - j))
            self.fuse.append(row)

    def forward(self, volumes: list[torch.Tensor]) -> list[torch.Tensor]:
        intra = [agg(v) for agg, v in zip(self.intra, volumes, strict=True)]
        out = []
        for i, row in enumerate(self.fuse):
            total = intra[i]
            for j, fn in enumerate(row):
                if j == i:
                    continue
                y = fn(intra[j])
                if j > i:
                    y = F.interpolate(
                        y, size=total.shape[-2:], mode="bilinear", align_corners=False
                    )
                total = total + y
            out.append(F.relu(total) if self.relu_out else total)
        return out
