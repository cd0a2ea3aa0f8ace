"""Typed, frozen configs of the stereo nets and their CPU / paper presets.

A :class:`StereoConfig` fully describes one net: which architecture (``name``), the disparity
range, the two input modalities and whether their feature branches are shared. The YAML files
under ``configs/stereo/`` hold the same presets (a test keeps them equal to :func:`preset`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

from evstereo.config import from_dict
from evstereo.errors import ConfigError

OptionsT = TypeVar("OptionsT")

ModalityKind = Literal["image", "recon", "voxel"]


@dataclass(frozen=True)
class Modality:
    """One input modality of a stereo net.

    Attributes:
        kind: ``"image"`` (an intensity frame), ``"recon"`` (an image reconstructed from
            events) or ``"voxel"`` (an event voxel grid fed directly).
        channels: ``C`` of the ``(N, C, H, W)`` input (1 or 3 for images, ``B`` for voxels).
    """

    kind: ModalityKind = "image"
    channels: int = 1

    def __post_init__(self) -> None:
        if self.channels < 1:
            raise ConfigError(f"Modality.channels must be >= 1, got {self.channels}")


@dataclass(frozen=True)
class AANetOptions:
    """Options of the AANet-style net (``StereoConfig.name == "aanet"``).

    Attributes:
        num_fusions: adaptive aggregation modules stacked (the paper uses 6).
        num_deformable: how many of the last fusions use deformable intra-scale blocks (3).
        blocks_per_fusion: intra-scale residual blocks per scale in each fusion.
        deformable_groups: deformable groups of ``deform_conv2d`` (2).
        deformable_dilation: dilation of the deformable 3x3 kernels (2).
    """

    num_fusions: int = 6
    num_deformable: int = 3
    blocks_per_fusion: int = 1
    deformable_groups: int = 2
    deformable_dilation: int = 2


@dataclass(frozen=True)
class DeepPrunerOptions:
    """Options of the DeepPruner-style net (``StereoConfig.name == "deeppruner"``).

    Attributes:
        mode: ``"best"`` works at 1/4 (``scales[0] == 4``), ``"fast"`` at 1/8 (``scales[0] == 8``).
        patchmatch_samples: samples per pixel of the differentiable PatchMatch (12).
        patchmatch_iterations: propagation + evaluation rounds (2).
        propagation_filter: width of the one-hot propagation filters (3).
        pruned_samples: samples drawn uniformly in the predicted range (7).
        range_width: channels of the confidence range predictor.
        aggregation_width: channels of the 3-D cost aggregation.
    """

    mode: Literal["best", "fast"] = "best"
    patchmatch_samples: int = 12
    patchmatch_iterations: int = 2
    propagation_filter: int = 3
    pruned_samples: int = 7
    range_width: int = 32
    aggregation_width: int = 32


@dataclass(frozen=True)
class StereoConfig:
    """Architecture of one multi-modal stereo net.

    Attributes:
        name: registry name, ``"aanet"`` or ``"deeppruner"``.
        max_disp_px: disparity search range at full resolution, pixels (candidates ``[0, max)``).
        feature_sharing: ``"shared"`` (one trunk, a per-channel-count input stem) or
            ``"modality_specific"`` (one stem and trunk per modality kind: the paper's ``*``).
        left_modality, right_modality: the default inputs of :meth:`StereoNet.forward`.
        scales: down-sampling factor of each feature pyramid level, finest first; successive
            ratios 2 (e.g. ``(3, 6, 12)`` as AANet, ``(4, 8, 16)`` at CPU scale).
        stem_width: channels of the full-resolution input stem (also the refinement's guide).
        widths: channels of the trunk at each pyramid level.
        feature_width: channels of the feature pyramid outputs (all levels).
        res_blocks: residual blocks per trunk level.
        correlation: ``"normalized"`` (cosine of L2-normalised features times a learnable
            temperature) or ``"mean"`` (mean over channels of the products, as AANet).
        temperature_init: starting temperature of the normalised correlation.
        refinement_scales: output scale of each refinement stage, non-increasing, e.g.
            ``(2, 1)``; empty = none.
        refinement_width: channels of the refinement nets.
        aanet, deeppruner: architecture-specific options of the two shipped nets.
        options: the options of any other registered net, as a mapping that the options
            dataclass it registered with checks (:meth:`net_options`); empty for the shipped
            nets.
    """

    name: str = "aanet"
    max_disp_px: int = 48
    feature_sharing: Literal["shared", "modality_specific"] = "modality_specific"
    left_modality: Modality = field(default_factory=lambda: Modality("image", 1))
    right_modality: Modality = field(default_factory=lambda: Modality("recon", 1))
    scales: tuple[int, ...] = (4, 8, 16)
    stem_width: int = 16
    widths: tuple[int, ...] = (16, 24, 32)
    feature_width: int = 24
    res_blocks: int = 1
    correlation: Literal["normalized", "mean"] = "normalized"
    temperature_init: float = 10.0
    refinement_scales: tuple[int, ...] = (2, 1)
    refinement_width: int = 16
    aanet: AANetOptions = field(default_factory=AANetOptions)
    deeppruner: DeepPrunerOptions = field(default_factory=DeepPrunerOptions)
    options: dict[str, Any] = field(default_factory=dict, hash=False)

    def net_options(self, cls: type[OptionsT]) -> OptionsT:
        """:attr:`options` as the net's options dataclass ``cls`` (strict: unknown keys and
        wrong types are errors).

        Raises:
            ConfigError: an option ``cls`` does not have, or a value of the wrong type.
        """
        return from_dict(cls, self.options, where=f"the '{self.name}' options")

    def __post_init__(self) -> None:
        if self.max_disp_px < 2:
            raise ConfigError(f"max_disp_px must be >= 2, got {self.max_disp_px}")
        if not self.scales or any(s < 1 for s in self.scales):
            raise ConfigError(f"scales must be positive factors, got {self.scales}")
        if _prime_factors(self.scales[0]) is None:
            raise ConfigError(f"scales[0] must be a product of 2s and 3s, got {self.scales[0]}")
        for a, b in zip(self.scales, self.scales[1:], strict=False):
            if b != 2 * a:
                raise ConfigError(f"successive scales must double, got {self.scales}")
        if len(self.widths) != len(self.scales):
            raise ConfigError(
                f"widths needs one entry per scale ({len(self.scales)}), got {self.widths}"
            )
        previous = self.scales[0]
        for s in self.refinement_scales:
            if s < 1 or s > previous or self.scales[-1] % s:
                raise ConfigError(
                    "refinement scales must not increase, start at most at scales[0]="
                    f"{self.scales[0]} and divide scales[-1]={self.scales[-1]}, got "
                    f"{self.refinement_scales}"
                )
            previous = s
        if self.left_modality.kind == self.right_modality.kind and (
            self.left_modality.channels != self.right_modality.channels
        ):
            raise ConfigError(
                f"both inputs are '{self.left_modality.kind}' but have different channel "
                f"counts ({self.left_modality.channels} and {self.right_modality.channels})"
            )
        if self.temperature_init <= 0:
            raise ConfigError(f"temperature_init must be > 0, got {self.temperature_init}")
        dp = self.deeppruner
        if self.name == "deeppruner":
            want = {"best": 4, "fast": 8}[dp.mode]
            if self.scales[0] != want:
                raise ConfigError(
                    f"deeppruner mode '{dp.mode}' works at 1/{want}: scales[0] must be {want}, "
                    f"got {self.scales[0]}"
                )
            if dp.patchmatch_samples < 2 or dp.pruned_samples < 2:
                raise ConfigError("deeppruner needs >= 2 PatchMatch and >= 2 pruned samples")
            if dp.propagation_filter < 1 or dp.propagation_filter % 2 == 0:
                raise ConfigError(f"propagation_filter must be odd, got {dp.propagation_filter}")
        if self.name == "aanet" and not 0 <= self.aanet.num_deformable <= self.aanet.num_fusions:
            raise ConfigError(
                f"aanet.num_deformable must be in [0, num_fusions={self.aanet.num_fusions}], "
                f"got {self.aanet.num_deformable}"
            )

    @property
    def modalities(self) -> tuple[Modality, ...]:
        """The distinct declared modalities, left first."""
        if self.left_modality.kind == self.right_modality.kind:
            return (self.left_modality,)
        return (self.left_modality, self.right_modality)

    @property
    def size_multiple(self) -> int:
        """Inputs are padded inside the net to a multiple of this (the coarsest scale)."""
        return self.scales[-1]


def _prime_factors(n: int) -> list[int] | None:
    """Factor ``n`` into 2s and 3s (largest first), or None when other primes divide it."""
    factors = []
    for p in (3, 2):
        while n % p == 0:
            factors.append(p)
            n //= p
    return factors if n == 1 else None


def stride_factors(scale: int) -> list[int]:
    """Strides (2s and 3s) whose product is ``scale``: ``stride_factors(12) == [3, 2, 2]``."""
    factors = _prime_factors(scale)
    if factors is None:
        raise ConfigError(f"scale {scale} is not a product of 2s and 3s")
    return factors


_CPU_COMMON = dict(
    max_disp_px=48,
    scales=(4, 8, 16),
    stem_width=16,
    widths=(24, 32, 48),
    feature_width=32,
    res_blocks=1,
    refinement_scales=(2,),
    refinement_width=16,
)

_PAPER_COMMON = dict(
    max_disp_px=192,
    scales=(3, 6, 12),
    stem_width=32,
    widths=(64, 128, 160),
    feature_width=128,
    res_blocks=2,
    refinement_scales=(2, 1),
    refinement_width=32,
)

PRESETS: dict[tuple[str, str], StereoConfig] = {
    ("aanet", "cpu"): StereoConfig(
        name="aanet",
        **_CPU_COMMON,
        aanet=AANetOptions(num_fusions=3, num_deformable=1, blocks_per_fusion=1),
    ),
    ("aanet", "paper"): StereoConfig(
        name="aanet",
        **_PAPER_COMMON,
        aanet=AANetOptions(num_fusions=6, num_deformable=3, blocks_per_fusion=1),
    ),
    ("deeppruner", "cpu"): StereoConfig(
        name="deeppruner",
        **_CPU_COMMON,
        deeppruner=DeepPrunerOptions(
            mode="best",
            patchmatch_samples=8,
            patchmatch_iterations=1,
            pruned_samples=5,
            range_width=16,
            aggregation_width=12,
        ),
    ),
    ("deeppruner", "paper"): StereoConfig(
        name="deeppruner",
        **{**_PAPER_COMMON, "scales": (4, 8, 16), "feature_width": 32},
        deeppruner=DeepPrunerOptions(
            mode="best",
            patchmatch_samples=12,
            patchmatch_iterations=2,
            pruned_samples=7,
            range_width=32,
            aggregation_width=32,
        ),
    ),
}


def preset(name: str, size: str = "cpu") -> StereoConfig:
    """The preset config of ``name`` at ``size`` (``"cpu"`` or ``"paper"``).

    Raises:
        ConfigError: an unknown name or size (the message lists the known ones).
    """
    names = sorted({n for n, _ in PRESETS})
    if name not in names:
        raise ConfigError(f"unknown stereo net '{name}'; known nets are {names}")
    sizes = sorted({s for n, s in PRESETS if n == name})
    if size not in sizes:
        raise ConfigError(f"unknown size '{size}' for '{name}'; known sizes are {sizes}")
    return PRESETS[(name, size)]
