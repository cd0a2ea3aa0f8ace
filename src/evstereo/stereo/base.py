"""The interface every stereo net keeps: :class:`StereoNet` and its :class:`StereoOutput`.

Subclasses implement :meth:`StereoNet._predict` on inputs already padded to
``config.size_multiple``; the base class checks shapes, pads (replicate, bottom and right), crops
back, gets the right-view disparity by mirroring (:meth:`StereoNet.predict_both`) and splits
shared feature branches (:meth:`StereoNet.split_shared_features`).
"""

from __future__ import annotations

import abc
import copy
import dataclasses
from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.errors import ShapeError
from evstereo.stereo.config import StereoConfig
from evstereo.stereo.cost import upsample_disparity
from evstereo.stereo.features import BranchFeatures, FeatureBranches, split_branches
from evstereo.stereo.guidance import Guidance


@dataclass(frozen=True)
class StereoOutput:
    """What :meth:`StereoNet.forward` returns, in training and evaluation alike.

    Attributes:
        disparity: ``(N, 1, H, W)`` final left-view disparity, full-resolution pixels, >= 0.
        pyramid: intermediate and final disparities, coarse to fine, each upsampled
            (bilinearly) to ``(N, 1, H, W)`` and in full-resolution pixels, for multi-scale
            losses; ``pyramid[-1] is disparity``.
        pyramid_scales: the scale each ``pyramid`` entry was computed at (16 = 1/16).
        extras: net-specific ``(N, 1, H, W)`` maps in full-resolution pixels (DeepPruner:
            ``"min_disparity"`` and ``"max_disparity"``, its pruned search range).
    """

    disparity: torch.Tensor
    pyramid: tuple[torch.Tensor, ...]
    pyramid_scales: tuple[int, ...]
    extras: dict[str, torch.Tensor] = field(default_factory=dict)


def mirror(x: torch.Tensor) -> torch.Tensor:
    """Flip ``(N, C, H, W)`` horizontally."""
    return torch.flip(x, dims=(-1,))


class StereoNet(nn.Module, abc.ABC):
    """Base of the multi-modal stereo nets.

    Args:
        config: the architecture; ``config.left_modality`` and ``config.right_modality`` are
            the default inputs.
    """

    pyramid_outputs: int | None = None
    """Feature pyramid levels the subclass uses (finest first); None = all."""

    def __init__(self, config: StereoConfig) -> None:
        super().__init__()
        self.config = config
        self.features = FeatureBranches(config, self.pyramid_outputs)

    # -- subclasses --------------------------------------------------------------------------
    @abc.abstractmethod
    def _predict(
        self,
        left: BranchFeatures,
        right: BranchFeatures,
        guidance: Guidance | None = None,
    ) -> tuple[list[torch.Tensor], list[int], dict[str, torch.Tensor]]:
        """Disparities at native resolution, coarse to fine, their scales, and extras.

        Each disparity is ``(N, 1, H / s, W / s)`` in pixels of its own scale ``s``; extras
        are ``(N, 1, h, w)`` in pixels of their own grid. ``guidance`` (padded like the
        inputs) raises the finest volume's scores near its hints
        (:mod:`evstereo.stereo.guidance`); a net without a volume raises ConfigError.
        """

    # -- public ------------------------------------------------------------------------------
    def forward(
        self,
        left: torch.Tensor,
        right: torch.Tensor,
        *,
        left_modality: str | None = None,
        right_modality: str | None = None,
        guidance: Guidance | None = None,
    ) -> StereoOutput:
        """Left-view disparity of a rectified pair.

        Args:
            left: ``(N, C_l, H, W)`` float32 left-view input of ``left_modality``.
            right: ``(N, C_r, H, W)`` float32 right-view input of ``right_modality``.
            left_modality, right_modality: modality kinds choosing the feature branch of each
                input; default the config's. Any declared kind can go on either side.

        Returns:
            :class:`StereoOutput` at the input's ``H`` and ``W`` (any size; padded inside).

        Raises:
            ShapeError: inputs that are not 4-D, disagree in ``N``, ``H``, ``W`` or have the
                wrong channel count for their modality.
            ConfigError: a modality kind without a feature branch.
        """
        left_kind = left_modality or self.config.left_modality.kind
        right_kind = right_modality or self.config.right_modality.kind
        if left.ndim != 4 or right.ndim != 4:
            raise ShapeError(
                f"left and right must be (N, C, H, W), got {tuple(left.shape)} and "
                f"{tuple(right.shape)}"
            )
        if left.shape[0] != right.shape[0] or left.shape[-2:] != right.shape[-2:]:
            raise ShapeError(
                f"left {tuple(left.shape)} and right {tuple(right.shape)} must share N, H and W"
            )
        if not (left.is_floating_point() and right.is_floating_point()):
            raise ShapeError(f"inputs must be float tensors, got {left.dtype} and {right.dtype}")
        H, W = left.shape[-2:]
        if guidance is not None and guidance.hints.shape[-2:] != (H, W):
            raise ShapeError(f"hints are {tuple(guidance.hints.shape[-2:])} but the inputs {H}x{W}")
        m = self.config.size_multiple
        pad_h, pad_w = -H % m, -W % m
        if pad_h or pad_w:
            left = F.pad(left, (0, pad_w, 0, pad_h), mode="replicate")
            right = F.pad(right, (0, pad_w, 0, pad_h), mode="replicate")
            if guidance is not None:
                guidance = guidance.padded(pad_w, pad_h)
        left_feat, right_feat = self.features.pair(left, left_kind, right, right_kind)
        # a net without guidance support keeps the two-argument _predict
        disparities, scales, extras = (
            self._predict(left_feat, right_feat)
            if guidance is None
            else self._predict(left_feat, right_feat, guidance)
        )
        size = left.shape[-2:]

        def full(d: torch.Tensor) -> torch.Tensor:
            return upsample_disparity(d, size)[..., :H, :W]

        pyramid = tuple(full(d) for d in disparities)
        return StereoOutput(
            disparity=pyramid[-1],
            pyramid=pyramid,
            pyramid_scales=tuple(scales),
            extras={k: full(v) for k, v in extras.items()},
        )

    def predict_both(
        self,
        left: torch.Tensor,
        right: torch.Tensor,
        *,
        left_modality: str | None = None,
        right_modality: str | None = None,
        guidance: tuple[Guidance, Guidance] | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(D^l, D^r)``, both ``(N, 1, H, W)``, from one net.

        ``D^r`` comes from mirroring: the flipped right input goes through its own modality's
        branch as the new left view, the flipped left input as the new right view, and the
        result is flipped back onto the right grid. ``guidance`` holds the left view's and the
        right view's hints (each on its own grid).
        """
        left_kind = left_modality or self.config.left_modality.kind
        right_kind = right_modality or self.config.right_modality.kind
        left_guide, right_guide = guidance if guidance is not None else (None, None)
        d_left = self(
            left, right, left_modality=left_kind, right_modality=right_kind, guidance=left_guide
        ).disparity
        d_right = self(
            mirror(right),
            mirror(left),
            left_modality=right_kind,
            right_modality=left_kind,
            guidance=None if right_guide is None else right_guide.mirrored(),
        ).disparity
        return d_left, mirror(d_right)

    def split_shared_features(self) -> StereoNet:
        """A modality-specific copy of this shared net (see :func:`to_modality_specific`)."""
        return to_modality_specific(self)

    def num_parameters(self) -> int:
        """Trainable parameter count."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)


def to_modality_specific(net: StereoNet) -> StereoNet:
    """Copy a ``shared`` net into a ``modality_specific`` one with identical outputs.

    Each modality's new branch starts from the shared trunk and from the stem of its channel
    count; everything after the features is copied. ``net`` is left untouched.

    Raises:
        ConfigError: ``net`` is already modality-specific.
    """
    branches = split_branches(net.features)
    out = copy.deepcopy(net)
    out.features = branches
    out.config = dataclasses.replace(net.config, feature_sharing="modality_specific")
    return out
