"""AANet-style stereo net (after Xu and Zhang, "AANet: Adaptive Aggregation Network", CVPR 2020).

Feature pyramid at ``config.scales`` (AANet: 1/3, 1/6, 1/12) -> one correlation volume per
scale with ``ceil(max_disp_px / s)`` candidates -> ``num_fusions`` adaptive aggregation modules
(the last ``num_deformable`` with deformable intra-scale blocks) -> soft-argmin per scale ->
refinement stages up to full resolution. Sparse hints (:mod:`evstereo.stereo.guidance`) raise
the finest volume's scores before aggregation.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from evstereo.stereo.aggregation import AdaptiveAggregation
from evstereo.stereo.base import StereoNet
from evstereo.stereo.config import StereoConfig
from evstereo.stereo.cost import Correlation, soft_argmin
from evstereo.stereo.features import BranchFeatures
from evstereo.stereo.guidance import Guidance, guide_scores
from evstereo.stereo.refinement import Refinement


class AANet(StereoNet):
    """AANet-style multi-modal stereo net; see :class:`~evstereo.stereo.base.StereoNet`.

    ``pyramid`` holds the soft-argmin disparity of each scale (coarsest first) and then each
    refinement stage's output.

    Examples:
        >>> from evstereo.stereo import build_from_name
        >>> net = build_from_name("aanet", size="cpu").eval()
        >>> out = net(torch.rand(1, 1, 37, 53), torch.rand(1, 1, 37, 53))
        >>> tuple(out.disparity.shape), out.pyramid_scales
        ((1, 1, 37, 53), (16, 8, 4, 2))
    """

    def __init__(self, config: StereoConfig) -> None:
        super().__init__(config)
        self.num_disp = tuple(math.ceil(config.max_disp_px / s) for s in config.scales)
        self.correlations = nn.ModuleList(
            Correlation(config.correlation, config.temperature_init) for _ in config.scales
        )
        opts = config.aanet
        first_deformable = opts.num_fusions - opts.num_deformable
        self.aggregation = nn.ModuleList(
            AdaptiveAggregation(
                self.num_disp,
                blocks=opts.blocks_per_fusion,
                deformable=i >= first_deformable,
                dilation=opts.deformable_dilation,
                groups=opts.deformable_groups,
                relu_out=i < opts.num_fusions - 1,
            )
            for i in range(opts.num_fusions)
        )
        self.refinement = Refinement(
            guide_width=config.stem_width,
            width=config.refinement_width,
            scales=config.refinement_scales,
            max_disp_px=config.max_disp_px,
        )

    def _predict(
        self, left: BranchFeatures, right: BranchFeatures, guidance: Guidance | None = None
    ) -> tuple[list[torch.Tensor], list[int], dict[str, torch.Tensor]]:
        volumes = [
            corr.volume(fl, fr, d)  # (N, D_i, H_i, W_i)
            for corr, fl, fr, d in zip(
                self.correlations, left.pyramid, right.pyramid, self.num_disp, strict=True
            )
        ]
        if guidance is not None:
            volumes[0] = guide_scores(volumes[0], guidance, self.config.scales[0])
        for module in self.aggregation:
            volumes = module(volumes)
        per_scale = [soft_argmin(v) for v in volumes]  # finest first, (N, 1, H_i, W_i)
        refined = self.refinement(per_scale[0], left.stem)
        disparities = per_scale[::-1] + refined
        scales = list(self.config.scales[::-1]) + list(self.config.refinement_scales)
        return disparities, scales, {}
