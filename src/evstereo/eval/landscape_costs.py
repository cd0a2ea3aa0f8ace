"""The per-pixel matching errors a loss landscape averages (:mod:`evstereo.eval.landscape`).

Each error compares the left image with the right view warped to the left by a disparity
(``W[f](x) = f(x - D(x))``, bilinear, border repeated, as ``L_gd`` warps). Gradient maps and
census bits are computed on each image's own grid and then warped, as ``L_gd`` does.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from evstereo.errors import ConfigError
from evstereo.geometry import sample_at_offset
from evstereo.losses import downsample_pair, gradient_magnitude, ssim

LOSSES: tuple[str, ...] = ("l1", "l1_grad", "ssim", "ssim_grad", "ssim_grad_ms", "census", "zncc")
"""Known losses: L1 of the images, L1 of their gradient magnitudes, SSIM of the images, SSIM of
the gradient magnitudes at one scale (the paper's ``L_gd``) and at the recipe's scales, a census
(Hamming) cost and a zero-mean normalised cross-correlation cost."""


def census_transform(image: torch.Tensor, window: int = 5) -> torch.Tensor:
    """Census bits: for each of the ``K = window^2 - 1`` neighbours, 1 where it is darker than
    the centre (replicate border).

    Args:
        image: ``(N, 1, H, W)``.

    Returns:
        ``(N, K, H, W)`` float 0/1.
    """
    r = window // 2
    padded = F.pad(image, (r, r, r, r), mode="replicate")
    H, W = image.shape[-2:]
    bits = [
        (padded[..., i : i + H, j : j + W] < image).to(image.dtype)
        for i in range(window)
        for j in range(window)
        if (i, j) != (r, r)
    ]
    return torch.cat(bits, dim=1)


def _box_mean(x: torch.Tensor, window: int) -> torch.Tensor:
    r = window // 2
    return F.avg_pool2d(F.pad(x, (r, r, r, r), mode="replicate"), window, stride=1)


def zncc(x: torch.Tensor, y: torch.Tensor, window: int = 9, eps: float = 1e-8) -> torch.Tensor:
    """Zero-mean normalised cross-correlation over ``window`` x ``window`` boxes, per pixel.

    ``cov(x, y) / sqrt(var x var y + eps)`` of the local box statistics: the image-level
    analogue of the nets' normalised (cosine) feature correlation.

    Args:
        x, y: ``(N, 1, H, W)``.

    Returns:
        ``(N, 1, H, W)`` in about ``[-1, 1]``.
    """
    mx, my = _box_mean(x, window), _box_mean(y, window)
    var_x = (_box_mean(x * x, window) - mx * mx).clamp_min(0)
    var_y = (_box_mean(y * y, window) - my * my).clamp_min(0)
    cov = _box_mean(x * y, window) - mx * my
    return cov / torch.sqrt(var_x * var_y + eps)


def masked_means(error: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """``(N, C, H, W)`` errors, ``(1, 1, H, W)`` bool mask -> ``(N,)`` means over mask and C."""
    weight = mask.to(error.dtype)
    return (error * weight).sum(dim=(1, 2, 3)) / (weight.sum() * error.shape[1]).clamp_min(1.0)


def _warp(image: torch.Tensor, disparity: torch.Tensor) -> torch.Tensor:
    return sample_at_offset(image, -disparity, padding_mode="border")[0]


@dataclass(frozen=True)
class CostSettings:
    """Window sizes and scales of the errors (pixels).

    Attributes:
        scales: the ``L_gd`` scales of ``ssim_grad_ms`` (the recipe's ``(1, 2, 4)``).
        ssim_window, ssim_sigma: the SSIM Gaussian window (the losses' 11 and 1.5).
        census_window: the census neighbourhood's side.
        zncc_window: the ZNCC box's side.
    """

    scales: tuple[int, ...] = (1, 2, 4)
    ssim_window: int = 11
    ssim_sigma: float = 1.5
    census_window: int = 5
    zncc_window: int = 9

    def __post_init__(self) -> None:
        if not self.scales or any(int(s) != s or s < 1 for s in self.scales):
            raise ConfigError(f"scales must be positive integers, got {self.scales}")
        for name in ("ssim_window", "census_window", "zncc_window"):
            value = getattr(self, name)
            if value < 1 or value % 2 == 0:
                raise ConfigError(f"{name} must be odd and positive, got {value}")


def error_map(
    loss: str,
    left: torch.Tensor,
    right: torch.Tensor,
    disparity: torch.Tensor,
    settings: CostSettings = CostSettings(),
) -> torch.Tensor:
    """Per-pixel error of one single-scale loss (all but ``ssim_grad_ms``).

    ``l1``: ``|I^l - W[I^r]|``; ``l1_grad``: ``|G(I^l) - W[G(I^r)]|`` with ``G`` the gradient
    magnitude (:func:`evstereo.losses.gradient_magnitude`); ``ssim``: ``(1 - SSIM(I^l,
    W[I^r])) / 2``; ``ssim_grad``: ``(1 - SSIM(G(I^l), W[G(I^r)])) / 2`` (the left view of
    ``L_gd`` with rho 1); ``census``: the mean over the ``K`` census bits of ``|b^l - W[b^r]|``
    (a soft Hamming distance); ``zncc``: ``(1 - ZNCC(I^l, W[I^r])) / 2``.

    Args:
        loss: a name of :data:`LOSSES` but ``ssim_grad_ms``.
        left: ``(1, 1, H, W)`` intensity image; right: ``(1, 1, H, W)`` right-view modality.
        disparity: ``(N, 1, H, W)`` disparities to warp by, pixels.

    Returns:
        ``(N, C, H, W)`` errors in [0, 1] (``C = K`` for the census, 1 otherwise).

    Raises:
        ConfigError: an unknown loss.
    """
    n = disparity.shape[0]
    if loss in ("l1_grad", "ssim_grad"):
        left, right = gradient_magnitude(left), gradient_magnitude(right)
    elif loss == "census":
        left = census_transform(left, settings.census_window)
        right = census_transform(right, settings.census_window)
    elif loss not in ("l1", "ssim", "zncc"):
        raise ConfigError(f"unknown single-scale loss {loss!r}; known: {list(LOSSES)}")
    warped = _warp(right.expand(n, -1, -1, -1), disparity)
    left = left.expand(n, -1, -1, -1)
    if loss in ("ssim", "ssim_grad"):
        return (1.0 - ssim(left, warped, settings.ssim_window, settings.ssim_sigma)) / 2.0
    if loss == "zncc":
        return (1.0 - zncc(left, warped, settings.zncc_window)) / 2.0
    return (left - warped).abs()


def loss_values(
    loss: str,
    left: torch.Tensor,
    right: torch.Tensor,
    disparity: torch.Tensor,
    mask: torch.Tensor,
    settings: CostSettings = CostSettings(),
) -> torch.Tensor:
    """Mean error of ``loss`` over the pixels of ``mask``, one value per disparity.

    ``ssim_grad_ms`` is the plain mean over ``settings.scales`` of ``ssim_grad`` on the
    area-downsampled images and disparities (:func:`evstereo.losses.downsample_pair`), the mask
    downsampled by majority, as :func:`evstereo.losses.gradient_consistency_multiscale` does.

    Args:
        left, right: ``(1, 1, H, W)``; disparity: ``(N, 1, H, W)`` pixels;
        mask: ``(1, 1, H, W)`` bool.

    Returns:
        ``(N,)`` float tensor.
    """
    if loss != "ssim_grad_ms":
        return masked_means(error_map(loss, left, right, disparity, settings), mask)
    total = 0.0
    for s in settings.scales:
        left_s, d_s = downsample_pair(left, disparity, s)
        right_s, _ = downsample_pair(right, None, s)
        mask_s = downsample_pair(mask.to(left.dtype), None, s)[0] > 0.5  # majority, as L_gd
        total = total + masked_means(error_map("ssim_grad", left_s, right_s, d_s, settings), mask_s)
    return total / len(settings.scales)
