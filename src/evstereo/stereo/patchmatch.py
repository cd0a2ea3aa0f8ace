"""Differentiable PatchMatch (after DeepPruner, Duggal et al., ICCV 2019).

``K`` disparity samples per pixel are initialised in ``K`` equal bins of ``[0, max_disp]``
(uniformly at random inside each bin when training, at the bin centres when evaluating, so that
predictions are deterministic), then for each iteration propagated horizontally and vertically:
each sample is replaced by a softmax-weighted mean of itself and its neighbours' samples (the
one-hot filters of width ``F``), weighted by their feature correlation.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.stereo.cost import Correlation


def initial_samples(
    like: torch.Tensor,
    num_samples: int,
    max_disp: float,
    *,
    random: bool,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Stratified disparity samples in ``[0, max_disp]``.

    Args:
        like: ``(N, C, H, W)`` tensor giving batch, size, device and dtype.
        num_samples: ``K``.
        max_disp: upper end of the range, pixels of ``like``'s grid.
        random: draw uniformly inside each of the ``K`` bins (from ``generator``, or the global
            torch RNG when None); otherwise take the bin centres.

    Returns:
        ``(N, K, H, W)``; sample ``k`` lies in ``[k, k + 1] * max_disp / K``.

    Examples:
        >>> initial_samples(torch.zeros(1, 1, 1, 1), 4, 8.0, random=False).flatten().tolist()
        [1.0, 3.0, 5.0, 7.0]
    """
    N, _, H, W = like.shape
    k = torch.arange(num_samples, device=like.device, dtype=like.dtype).view(1, -1, 1, 1)
    if random:
        u = torch.rand(
            (N, num_samples, H, W), generator=generator, dtype=like.dtype, device=like.device
        )
    else:
        u = torch.full((N, num_samples, H, W), 0.5, dtype=like.dtype, device=like.device)
    return (k + u) * (max_disp / num_samples)


def propagate(samples: torch.Tensor, width: int, direction: str) -> torch.Tensor:
    """Neighbours' samples: the outputs of ``width`` one-hot filters along one axis.

    Args:
        samples: ``(N, K, H, W)``.
        width: ``F``, odd; offsets ``-(F // 2) .. F // 2``.
        direction: ``"horizontal"`` or ``"vertical"``.

    Returns:
        ``(N, K, F, H, W)``; entry ``f`` is the sample of the neighbour at offset
        ``f - F // 2`` (replicated at the borders).

    Examples:
        >>> s = torch.arange(3.0).view(1, 1, 1, 3)
        >>> propagate(s, 3, "horizontal")[0, 0, :, 0].tolist()
        [[0.0, 0.0, 1.0], [0.0, 1.0, 2.0], [1.0, 2.0, 2.0]]
    """
    r = width // 2
    H, W = samples.shape[-2:]
    if direction == "horizontal":
        padded = F.pad(samples, (r, r, 0, 0), mode="replicate")
        shifted = [padded[..., :, i : i + W] for i in range(width)]
    elif direction == "vertical":
        padded = F.pad(samples, (0, 0, r, r), mode="replicate")
        shifted = [padded[..., i : i + H, :] for i in range(width)]
    else:
        raise ValueError(f"direction must be 'horizontal' or 'vertical', got {direction!r}")
    return torch.stack(shifted, dim=2)


class PatchMatch(nn.Module):
    """Differentiable PatchMatch on one pair of feature maps.

    ``forward(left, right)`` with ``(N, C, H, W)`` features returns ``(samples, scores)``, both
    ``(N, K, H, W)``: disparities in pixels of the feature grid and their correlation scores.

    Args:
        num_samples: ``K``.
        iterations: propagation rounds (each horizontal then vertical).
        filter_width: ``F`` of the one-hot propagation filters.
        max_disp: range, pixels of the feature grid.
        correlation: the scoring function.
    """

    def __init__(
        self,
        *,
        num_samples: int,
        iterations: int,
        filter_width: int,
        max_disp: float,
        correlation: Correlation,
    ) -> None:
        super().__init__()
        self.num_samples = num_samples
        self.iterations = iterations
        self.filter_width = filter_width
        self.max_disp = max_disp
        self.correlation = correlation

    def forward(
        self,
        left: torch.Tensor,
        right: torch.Tensor,
        *,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        N, _, H, W = left.shape
        K, Fw = self.num_samples, self.filter_width
        samples = initial_samples(left, K, self.max_disp, random=self.training, generator=generator)
        for _ in range(self.iterations):
            for direction in ("horizontal", "vertical"):
                candidates = propagate(samples, Fw, direction)  # (N, K, F, H, W)
                scores = self.correlation.at(left, right, candidates.flatten(1, 2))
                weights = torch.softmax(scores.view(N, K, Fw, H, W), dim=2)
                samples = (weights * candidates).sum(dim=2)  # (N, K, H, W)
        return samples, self.correlation.at(left, right, samples)
