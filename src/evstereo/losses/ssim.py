"""Structural similarity (SSIM) with a Gaussian window, as a per-pixel map."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.errors import ConfigError, ShapeError
from evstereo.losses._checks import check_image

_PADDING = ("replicate", "reflect", "zeros")


def gaussian_window(window: int, sigma: float, *, dtype=torch.float32, device=None) -> torch.Tensor:
    """Normalised 1-D Gaussian ``g(k) ∝ exp(-(k - (window - 1) / 2)^2 / (2 sigma^2))``.

    Returns:
        ``(window,)`` tensor summing to 1.
    """
    if window < 1 or window % 2 == 0:
        raise ConfigError(f"SSIM window must be an odd positive size, got {window}")
    if not sigma > 0:
        raise ConfigError(f"SSIM sigma must be positive, got {sigma}")
    k = torch.arange(window, dtype=dtype, device=device) - (window - 1) / 2
    g = torch.exp(-(k * k) / (2.0 * sigma * sigma))
    return g / g.sum()


def _blur(x: torch.Tensor, g: torch.Tensor, padding: str) -> torch.Tensor:
    """Separable Gaussian blur of every channel of ``x`` ``(N, C, H, W)``, same size out."""
    N, C, H, W = x.shape
    r = g.numel() // 2
    if padding == "reflect" and min(H, W) <= r:
        raise ShapeError(
            f"reflect padding needs H and W > {r} for a {g.numel()}-pixel window, "
            f"got {(H, W)}; use padding='replicate'"
        )
    if padding == "zeros":
        x = F.pad(x, (r, r, r, r))
    else:
        x = F.pad(x, (r, r, r, r), mode=padding)
    # Weighted sums of shifted slices instead of conv2d: on CPU the backward pass of a
    # one-channel convolution is several times slower than these element-wise sums.
    weights = g.tolist()
    rows = x[..., :, 0:W] * weights[0]
    for k in range(1, len(weights)):
        rows.add_(x[..., :, k : k + W], alpha=weights[k])
    out = rows[..., 0:H, :] * weights[0]
    for k in range(1, len(weights)):
        out.add_(rows[..., k : k + H, :], alpha=weights[k])
    return out


def ssim(
    x: torch.Tensor,
    y: torch.Tensor,
    window: int = 11,
    sigma: float = 1.5,
    c1: float = 0.01**2,
    c2: float = 0.03**2,
    *,
    padding: str = "replicate",
) -> torch.Tensor:
    """Per-pixel SSIM map with local Gaussian-weighted statistics.

    SSIM(x, y) = ((2 mu_x mu_y + c1) (2 sigma_xy + c2)) / ((mu_x^2 + mu_y^2 + c1) (sigma_x^2 +
    sigma_y^2 + c2)), with mu = G * x, sigma_x^2 = G * x^2 - mu_x^2, sigma_xy = G * (x y) -
    mu_x mu_y, and G the normalised ``window`` x ``window`` Gaussian of width ``sigma`` (px),
    applied per channel. ``c1``, ``c2`` assume values of order 1 (images in [0, 1]).

    Args:
        x, y: ``(N, C, H, W)`` float tensors of the same shape.
        window: odd window size in pixels (11, as in the original SSIM paper).
        sigma: Gaussian standard deviation in pixels.
        c1, c2: stabilising constants.
        padding: border handling of the local statistics: ``"replicate"`` (default; works at
            any size, constant images stay constant), ``"reflect"`` or ``"zeros"`` (what many
            public SSIM losses do; it darkens the local means within ``window // 2`` px of the
            border).

    Returns:
        ``(N, C, H, W)`` SSIM map in ``[-1, 1]``; 1 where ``x == y``.

    Raises:
        ShapeError: ``x`` and ``y`` differ in shape or are not ``(N, C, H, W)``.
        ConfigError: an even window, a non-positive sigma or an unknown padding.

    Examples:
        >>> x = torch.rand(1, 1, 16, 16)
        >>> ssim(x, x).shape
        torch.Size([1, 1, 16, 16])
    """
    check_image(x, "x")
    check_image(y, "y")
    if x.shape != y.shape:
        raise ShapeError(
            f"ssim needs x and y of one shape, got {tuple(x.shape)} and {tuple(y.shape)}"
        )
    if padding not in _PADDING:
        raise ConfigError(f"unknown SSIM padding {padding!r}; known: {list(_PADDING)}")
    g = gaussian_window(window, sigma, dtype=x.dtype, device=x.device)
    C = x.shape[1]
    stats = _blur(torch.cat((x, y, x * x, y * y, x * y), dim=1), g, padding)  # (N, 5C, H, W)
    mu_x, mu_y, e_xx, e_yy, e_xy = stats.split(C, dim=1)
    var_x = e_xx - mu_x * mu_x
    var_y = e_yy - mu_y * mu_y
    cov = e_xy - mu_x * mu_y
    num = (2.0 * mu_x * mu_y + c1) * (2.0 * cov + c2)
    den = (mu_x * mu_x + mu_y * mu_y + c1) * (var_x + var_y + c2)
    return num / den


class SSIM(nn.Module):
    """Module form of :func:`ssim`; stores the hyper-parameters only.

    Examples:
        >>> SSIM(window=7)(torch.ones(1, 1, 8, 8), torch.ones(1, 1, 8, 8)).mean().item()
        1.0
    """

    def __init__(
        self,
        window: int = 11,
        sigma: float = 1.5,
        c1: float = 0.01**2,
        c2: float = 0.03**2,
        *,
        padding: str = "replicate",
    ) -> None:
        super().__init__()
        gaussian_window(window, sigma)  # validate early
        if padding not in _PADDING:
            raise ConfigError(f"unknown SSIM padding {padding!r}; known: {list(_PADDING)}")
        if not (math.isfinite(c1) and math.isfinite(c2)) or c1 < 0 or c2 < 0:
            raise ConfigError(f"SSIM constants must be finite and >= 0, got c1={c1}, c2={c2}")
        self.window, self.sigma, self.c1, self.c2, self.padding = window, sigma, c1, c2, padding

    def forward(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return ssim(x, y, self.window, self.sigma, self.c1, self.c2, padding=self.padding)
