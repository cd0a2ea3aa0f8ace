"""DeepPruner-style stereo net (after Duggal et al., "DeepPruner", ICCV 2019).

At the working scale ``s = scales[0]`` (1/4 "best", 1/8 "fast"): differentiable PatchMatch
(:mod:`~evstereo.stereo.patchmatch`) -> a confidence range predictor (a small hourglass on the
samples, their scores and the left features) giving a per-pixel ``[min, max]`` disparity around
the PatchMatch estimate -> ``pruned_samples`` disparities uniformly in that range -> a 3-D cost
aggregation over them (projected left features, projected right features warped to each sample,
their correlation, the sample) ->
soft-argmin -> refinement stages to full resolution.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.errors import ConfigError
from evstereo.stereo.base import StereoNet
from evstereo.stereo.config import StereoConfig
from evstereo.stereo.cost import Correlation, sample_along_rows, soft_argmin
from evstereo.stereo.features import BranchFeatures, conv_bn_relu
from evstereo.stereo.guidance import Guidance
from evstereo.stereo.patchmatch import PatchMatch
from evstereo.stereo.refinement import Refinement


class RangePredictor(nn.Module):
    """Per-pixel ``[min, max]`` disparity around a centre estimate.

    ``forward(x, centre, max_disp)``: ``x`` ``(N, C_in, H, W)`` (``H``, ``W`` any), ``centre``
    ``(N, 1, H, W)`` in ``[0, max_disp]`` -> ``(low, high)``, each ``(N, 1, H, W)`` with
    ``0 <= low <= centre <= high <= max_disp``. The half-widths start near ``max_disp / 4``.
    """

    def __init__(self, c_in: int, width: int, max_disp: float) -> None:
        super().__init__()
        self.max_disp = max_disp
        self.enc0 = conv_bn_relu(c_in, width)
        self.enc1 = conv_bn_relu(width, 2 * width, stride=2)
        self.enc2 = conv_bn_relu(2 * width, 2 * width, stride=2)
        self.dec1 = conv_bn_relu(2 * width, 2 * width)
        self.dec0 = conv_bn_relu(2 * width, width)
        self.out = nn.Conv2d(width, 2, 3, padding=1)
        nn.init.zeros_(self.out.weight)
        start = max_disp / 4
        nn.init.constant_(self.out.bias, math.log(math.expm1(start)))  # softplus^-1(start)

    def forward(self, x: torch.Tensor, centre: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        e0 = self.enc0(x)
        e1 = self.enc1(e0)
        e2 = self.enc2(e1)
        d1 = self.dec1(F.interpolate(e2, size=e1.shape[-2:], mode="bilinear") + e1)
        d0 = self.dec0(F.interpolate(d1, size=e0.shape[-2:], mode="bilinear")) + e0
        half = F.softplus(self.out(d0))  # (N, 2, H, W)
        low = (centre - half[:, :1]).clamp(min=0.0)
        high = (centre + half[:, 1:]).clamp(max=self.max_disp)
        return low, high


class CostAggregation3d(nn.Module):
    """3-D convs over ``(N, C_in, S, H, W)`` -> scores ``(N, S, H, W)``."""

    def __init__(self, c_in: int, width: int) -> None:
        super().__init__()

        def block(a: int, b: int) -> nn.Sequential:
            return nn.Sequential(
                nn.Conv3d(a, b, 3, padding=1, bias=False), nn.BatchNorm3d(b), nn.ReLU(True)
            )

        self.head = block(c_in, width)
        self.body = nn.Sequential(block(width, width), block(width, width))
        self.out = nn.Conv3d(width, 1, 3, padding=1)

    def forward(self, volume: torch.Tensor) -> torch.Tensor:
        x = self.head(volume)
        x = x + self.body(x)
        return self.out(x).squeeze(1)


class DeepPruner(StereoNet):
    """DeepPruner-style multi-modal stereo net; see :class:`~evstereo.stereo.base.StereoNet`.

    ``pyramid`` holds the PatchMatch estimate and the aggregated disparity (both at the working
    scale), then each refinement stage; ``extras`` the pruned range ``min_disparity`` and
    ``max_disparity``. Training draws the PatchMatch initialisation from the global torch RNG
    (reproducible under ``torch.manual_seed``) or :attr:`generator` when set; evaluation uses
    fixed bin centres.

    Examples:
        >>> from evstereo.stereo import build_from_name
        >>> net = build_from_name("deeppruner", size="cpu").eval()
        >>> out = net(torch.rand(1, 1, 37, 53), torch.rand(1, 1, 37, 53))
        >>> tuple(out.disparity.shape), out.pyramid_scales, sorted(out.extras)
        ((1, 1, 37, 53), (4, 4, 2), ['max_disparity', 'min_disparity'])
    """

    pyramid_outputs = 1  # the working scale only; coarser levels add context top-down

    def __init__(self, config: StereoConfig) -> None:
        super().__init__(config)
        opts = config.deeppruner
        self.scale = config.scales[0]
        self.max_disp = config.max_disp_px / self.scale  # pixels of the working grid
        self.generator: torch.Generator | None = None
        self.patchmatch = PatchMatch(
            num_samples=opts.patchmatch_samples,
            iterations=opts.patchmatch_iterations,
            filter_width=opts.propagation_filter,
            max_disp=self.max_disp,
            correlation=Correlation(config.correlation, config.temperature_init),
        )
        f = config.feature_width
        self.range = RangePredictor(
            2 * opts.patchmatch_samples + f, opts.range_width, self.max_disp
        )
        a = opts.aggregation_width
        self.project = nn.Conv2d(f, a, 1)  # linear, so it commutes with the row sampling
        self.aggregation = CostAggregation3d(2 * a + 2, a)
        self.refinement = Refinement(
            guide_width=config.stem_width,
            width=config.refinement_width,
            scales=config.refinement_scales,
            max_disp_px=config.max_disp_px,
        )

    def _predict(
        self, left: BranchFeatures, right: BranchFeatures, guidance: Guidance | None = None
    ) -> tuple[list[torch.Tensor], list[int], dict[str, torch.Tensor]]:
        if guidance is not None:
            raise ConfigError(
                "guided matching needs a correlation volume over every candidate (aanet); "
                "deeppruner samples its candidates"
            )
        fl, fr = left.pyramid[0], right.pyramid[0]  # (N, C, h, w)
        samples, scores = self.patchmatch(fl, fr, generator=self.generator)
        centre = soft_argmin(scores, samples)  # (N, 1, h, w)
        norm = 1.0 / self.max_disp
        low, high = self.range(torch.cat((samples * norm, scores, fl), dim=1), centre)
        S = self.config.deeppruner.pruned_samples
        steps = torch.linspace(0, 1, S, device=fl.device, dtype=fl.dtype).view(1, S, 1, 1)
        pruned = low + (high - low) * steps  # (N, S, h, w)
        xs = torch.arange(fl.shape[-1], device=fl.device, dtype=fl.dtype)
        warped = sample_along_rows(self.project(fr), xs - pruned)  # (N, A, S, h, w)
        left_vol = self.project(fl).unsqueeze(2).expand_as(warped)
        corr = self.patchmatch.correlation.at(fl, fr, pruned).unsqueeze(1)  # (N, 1, S, h, w)
        volume = torch.cat((left_vol, warped, corr, (pruned * norm).unsqueeze(1)), dim=1)
        aggregated = soft_argmin(self.aggregation(volume), pruned)  # (N, 1, h, w)
        refined = self.refinement(aggregated, left.stem)
        disparities = [centre, aggregated, *refined]
        scales = [self.scale, self.scale, *self.config.refinement_scales]
        return disparities, scales, {"min_disparity": low, "max_disparity": high}
