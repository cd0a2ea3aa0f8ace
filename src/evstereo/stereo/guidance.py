"""Guided matching: sparse disparity hints raise a net's matching scores near them.

After Poggi et al., "Guided Stereo Matching" (CVPR 2019): where a sparse, confident disparity
``h`` is known for a pixel, the correlation volume is modulated by a Gaussian around ``h``
before aggregation, so that the net's own matching decides everywhere else and the hints spread
through its aggregation. Poggi et al. multiply a volume of non-negative features; a
normalised-correlation volume is signed, so here the Gaussian is *added*, scaled by each
pixel's own spread of scores:

    V'(d, x) = V(d, x) + v(x) · strength · std_d V(·, x) · exp(-(d - h(x) / s)² / (2 width²)),

with ``d`` the candidate index at the volume's scale ``s`` (full-resolution pixels per
candidate), ``h / s`` the hint in candidates, ``v(x) = 1`` where more than half of the
full-resolution pixels under the volume's pixel carry a hint (their mean is ``h``) and 0
elsewhere. ``strength`` 0 leaves the net as it is. The nets apply it at the finest scale of
their pyramid only (:meth:`evstereo.stereo.base.StereoNet.forward`). A net trained without
hints takes them zero-shot (``<model>+guided``, :mod:`evstereo.eval.guided`); one can also be
trained with them (``TrainConfig.guidance``). The defaults were chosen on the validation splits
by ``scripts/tune_guidance.py`` (``docs/results/guidance_val.md``).

Glossary: ``N`` batch, ``D`` candidates, ``h``, ``w`` the volume's rows and columns, ``H``,
``W`` the input's.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from evstereo.errors import ConfigError, ShapeError

DEFAULT_STRENGTH = 3.0
DEFAULT_WIDTH = 2.0
"""Chosen on the validation splits (``scripts/tune_guidance.py``), never on the real pairs."""


@dataclass(frozen=True)
class Guidance:
    """Sparse hints for one forward pass.

    Attributes:
        hints: ``(N, 1, H, W)`` float disparity of the view the net predicts, full-resolution
            pixels, NaN where there is no hint.
        strength: the Gaussian's height in units of each pixel's score spread, ``>= 0``.
        width: the Gaussian's standard deviation in candidates of the volume's scale, ``> 0``.
    """

    hints: torch.Tensor
    strength: float = DEFAULT_STRENGTH
    width: float = DEFAULT_WIDTH

    def __post_init__(self) -> None:
        if self.hints.ndim != 4 or self.hints.shape[1] != 1:
            raise ShapeError(f"hints must be (N, 1, H, W), got {tuple(self.hints.shape)}")
        if not self.strength >= 0 or not self.width > 0:
            raise ConfigError(
                f"guidance strength must be >= 0 and width > 0, got {self.strength} and "
                f"{self.width}"
            )

    def padded(self, pad_w: int, pad_h: int) -> Guidance:
        """The same hints padded at the right and bottom with NaN (no hint)."""
        if not (pad_w or pad_h):
            return self
        hints = F.pad(self.hints, (0, pad_w, 0, pad_h), value=float("nan"))
        return Guidance(hints, self.strength, self.width)

    def on(self, device: torch.device | str) -> Guidance:
        """The same hints, float32 on ``device``."""
        return Guidance(self.hints.to(device, torch.float32), self.strength, self.width)

    def mirrored(self) -> Guidance:
        """The hints flipped horizontally (for the mirrored pass of ``D^r``)."""
        return Guidance(torch.flip(self.hints, dims=(-1,)), self.strength, self.width)


def hints_at(hints: torch.Tensor, size: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
    """Full-resolution hints brought to a coarser grid: ``(mean hint, has hint)``, each
    ``(N, 1, h, w)``; a coarse pixel has a hint where more than half of the pixels under it do.

    Examples:
        >>> h = torch.tensor([[[[4.0, float("nan")], [6.0, 8.0]]]])
        >>> mean, has = hints_at(h, (1, 1))
        >>> mean.item(), has.item()
        (6.0, True)
    """
    known = torch.isfinite(hints)
    values = torch.where(known, hints, torch.zeros_like(hints))
    share = F.adaptive_avg_pool2d(known.to(values.dtype), size)
    mean = F.adaptive_avg_pool2d(values, size) / share.clamp_min(1e-6)
    return mean, share > 0.5


def guide_scores(volume: torch.Tensor, guidance: Guidance, scale: int) -> torch.Tensor:
    """``volume`` ``(N, D, h, w)`` of matching scores (higher = better) raised near the hints
    (module docstring); ``scale`` is its full-resolution pixels per candidate."""
    N, D, h, w = volume.shape
    if guidance.hints.shape[0] != N:
        raise ShapeError(f"hints are for {guidance.hints.shape[0]} pairs, the volume for {N}")
    if guidance.strength == 0:
        return volume
    mean, has = hints_at(guidance.hints.to(volume.dtype), (h, w))
    candidates = torch.arange(D, device=volume.device, dtype=volume.dtype).view(1, D, 1, 1)
    bump = torch.exp(-((candidates - mean / scale) ** 2) / (2.0 * guidance.width**2))
    spread = volume.detach().std(dim=1, keepdim=True)
    return volume + has.to(volume.dtype) * guidance.strength * spread * bump


__all__ = ["DEFAULT_STRENGTH", "DEFAULT_WIDTH", "Guidance", "guide_scores", "hints_at"]
