"""Feature branches: a per-modality input stem and a feature-pyramid trunk.

``shared`` nets hold one trunk and one stem per distinct input channel count (a 3-channel image
and a 5-bin voxel grid need different first convolutions, a 1-channel image and a 1-channel
reconstruction share theirs). ``modality_specific`` nets (the paper's ``*``) hold one stem and one
trunk per modality kind. :func:`split_branches` turns the first into the second, every new
branch starting from the shared weights.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.errors import ConfigError, ShapeError
from evstereo.stereo.config import Modality, StereoConfig, stride_factors


def conv_bn_relu(
    c_in: int, c_out: int, *, kernel: int = 3, stride: int = 1, dilation: int = 1, relu: bool = True
) -> nn.Sequential:
    """``Conv2d`` (no bias) + ``BatchNorm2d`` (+ ``ReLU``), 'same' padding for stride 1."""
    pad = dilation * (kernel - 1) // 2
    layers: list[nn.Module] = [
        nn.Conv2d(c_in, c_out, kernel, stride, pad, dilation=dilation, bias=False),
        nn.BatchNorm2d(c_out),
    ]
    if relu:
        layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class ResidualBlock(nn.Module):
    """Two 3x3 conv-BN layers with an identity shortcut: ``(N, C, H, W) -> (N, C, H, W)``."""

    def __init__(self, channels: int, *, dilation: int = 1) -> None:
        super().__init__()
        self.body = nn.Sequential(
            conv_bn_relu(channels, channels, dilation=dilation),
            conv_bn_relu(channels, channels, dilation=dilation, relu=False),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(x + self.body(x))


class InputStem(nn.Module):
    """Full-resolution stem, one 3x3 conv: ``(N, C_in, H, W) -> (N, stem_width, H, W)``."""

    def __init__(self, channels_in: int, width: int) -> None:
        super().__init__()
        self.body = conv_bn_relu(channels_in, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class PyramidTrunk(nn.Module):
    """Strided encoder plus a top-down feature pyramid.

    Input the stem output ``(N, stem_width, H, W)`` with ``H`` and ``W`` multiples of the
    coarsest scale; output one ``(N, feature_width, H / s, W / s)`` map per ``s`` in
    ``config.scales[:outputs]``, finest first (the coarser levels still feed them top-down).
    """

    def __init__(self, config: StereoConfig, outputs: int | None = None) -> None:
        super().__init__()
        widths = config.widths
        down: list[nn.Module] = []
        c = config.stem_width
        for stride in stride_factors(config.scales[0]):
            down.append(conv_bn_relu(c, widths[0], stride=stride))
            c = widths[0]
        self.levels = nn.ModuleList()
        for i, w in enumerate(widths):
            head = nn.Sequential(*down) if i == 0 else conv_bn_relu(widths[i - 1], w, stride=2)
            blocks = [ResidualBlock(w) for _ in range(config.res_blocks)]
            self.levels.append(nn.Sequential(head, *blocks))
        f = config.feature_width
        self.lateral = nn.ModuleList(nn.Conv2d(w, f, 1) for w in widths)
        self.outputs = len(widths) if outputs is None else outputs
        self.smooth = nn.ModuleList(conv_bn_relu(f, f) for _ in range(self.outputs))

    def forward(self, stem: torch.Tensor) -> list[torch.Tensor]:
        encoded = []
        x = stem
        for level in self.levels:
            x = level(x)
            encoded.append(x)
        out: list[torch.Tensor] = []
        top = None
        for i in reversed(range(len(encoded))):
            lat = self.lateral[i](encoded[i])
            if top is not None:
                lat = lat + F.interpolate(top, size=lat.shape[-2:], mode="nearest")
            top = lat
            if i < self.outputs:
                out.append(self.smooth[i](lat))
        return out[::-1]


@dataclass(frozen=True)
class BranchFeatures:
    """Features of one input.

    Attributes:
        stem: ``(N, stem_width, H, W)`` full-resolution features (the refinement's guide).
        pyramid: ``(N, feature_width, H / s, W / s)`` per scale ``s``, finest first.
    """

    stem: torch.Tensor
    pyramid: list[torch.Tensor]


def _stem_key(modality: Modality, sharing: str) -> str:
    return f"c{modality.channels}" if sharing == "shared" else modality.kind


def _trunk_key(modality: Modality, sharing: str) -> str:
    return "shared" if sharing == "shared" else modality.kind


class FeatureBranches(nn.Module):
    """The feature branches of a stereo net, selected per input by modality kind.

    ``forward(x, kind)`` maps ``(N, C, H, W)`` (``C`` the modality's channels) to
    :class:`BranchFeatures`; ``outputs`` pyramid levels (default all) are returned.
    """

    def __init__(self, config: StereoConfig, outputs: int | None = None) -> None:
        super().__init__()
        self.sharing = config.feature_sharing
        self.modalities = {m.kind: m for m in config.modalities}
        self.stems = nn.ModuleDict()
        self.trunks = nn.ModuleDict()
        for m in config.modalities:
            sk, tk = _stem_key(m, self.sharing), _trunk_key(m, self.sharing)
            if sk not in self.stems:
                self.stems[sk] = InputStem(m.channels, config.stem_width)
            if tk not in self.trunks:
                self.trunks[tk] = PyramidTrunk(config, outputs)

    def modality(self, kind: str) -> Modality:
        """The declared :class:`Modality` of ``kind``; ConfigError when there is no branch."""
        if kind not in self.modalities:
            raise ConfigError(
                f"this net has no feature branch for modality '{kind}'; it has "
                f"{sorted(self.modalities)}"
            )
        return self.modalities[kind]

    def _checked(self, x: torch.Tensor, kind: str) -> Modality:
        m = self.modality(kind)
        if x.ndim != 4 or x.shape[1] != m.channels:
            raise ShapeError(
                f"a '{kind}' input must be (N, {m.channels}, H, W), got {tuple(x.shape)}"
            )
        return m

    def forward(self, x: torch.Tensor, kind: str) -> BranchFeatures:
        m = self._checked(x, kind)
        stem = self.stems[_stem_key(m, self.sharing)](x)
        return BranchFeatures(stem=stem, pyramid=self.trunks[_trunk_key(m, self.sharing)](stem))

    def pair(
        self, left: torch.Tensor, left_kind: str, right: torch.Tensor, right_kind: str
    ) -> tuple[BranchFeatures, BranchFeatures]:
        """Features of both views; a stem or trunk that both views use runs once on both.

        Running a shared module on the two views as one batch makes BatchNorm's training
        statistics those of both views together, like the running statistics used at
        evaluation; two separate calls would normalise each view by its own statistics in
        training and by a mix at evaluation, and the net collapses in eval mode.

        Args:
            left, right: ``(N, C_l, H, W)`` and ``(N, C_r, H, W)`` inputs.
            left_kind, right_kind: their modality kinds.
        """
        ml, mr = self._checked(left, left_kind), self._checked(right, right_kind)
        N = left.shape[0]
        stem_l, stem_r = _stem_key(ml, self.sharing), _stem_key(mr, self.sharing)
        if stem_l == stem_r:
            s_left, s_right = self.stems[stem_l](torch.cat([left, right])).split(N)
        else:
            s_left, s_right = self.stems[stem_l](left), self.stems[stem_r](right)
        trunk_l, trunk_r = _trunk_key(ml, self.sharing), _trunk_key(mr, self.sharing)
        if trunk_l == trunk_r:
            both = self.trunks[trunk_l](torch.cat([s_left, s_right]))
            p_left, p_right = [p[:N] for p in both], [p[N:] for p in both]
        else:
            p_left, p_right = self.trunks[trunk_l](s_left), self.trunks[trunk_r](s_right)
        return BranchFeatures(stem=s_left, pyramid=p_left), BranchFeatures(
            stem=s_right, pyramid=p_right
        )


def split_branches(branches: FeatureBranches) -> FeatureBranches:
    """A modality-specific copy of shared ``branches``: each kind gets copies of its weights.

    The result computes exactly the same features as ``branches`` until trained apart.

    Raises:
        ConfigError: ``branches`` is already modality-specific.
    """
    if branches.sharing != "shared":
        raise ConfigError(
            f"only shared feature branches can be split, these are '{branches.sharing}'"
        )
    out = copy.deepcopy(branches)
    out.sharing = "modality_specific"
    out.stems = nn.ModuleDict()
    out.trunks = nn.ModuleDict()
    for kind, m in branches.modalities.items():
        out.stems[kind] = copy.deepcopy(branches.stems[_stem_key(m, "shared")])
        out.trunks[kind] = copy.deepcopy(branches.trunks[_trunk_key(m, "shared")])
    return out
