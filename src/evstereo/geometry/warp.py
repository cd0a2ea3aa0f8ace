"""Differentiable warps of images by disparity (``grid_sample``) and the left-right check.

Sign convention (``docs/conventions.md``): a point at column ``x_l`` of the left view is at
``x_r = x_l - d`` in the right view. ``D^l`` lives on the left grid, ``D^r`` on the right grid
(``x_l = x_r + D^r``). So the left view is rebuilt from the right by sampling the right image at
``x - D^l(x)``, and the right view from the left by sampling the left image at ``x + D^r(x)``.

Sub-pixel positions are sampled bilinearly; samples that fall outside the source image are zero
and flagged invalid in the returned mask.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from evstereo.errors import ShapeError


def _check_pair(image: torch.Tensor, disparity: torch.Tensor) -> None:
    if image.ndim != 4:
        raise ShapeError(f"image must be (N, C, H, W), got shape {tuple(image.shape)}")
    if disparity.ndim != 4 or disparity.shape[1] != 1:
        raise ShapeError(f"disparity must be (N, 1, H, W), got shape {tuple(disparity.shape)}")
    if image.shape[0] != disparity.shape[0] or image.shape[2:] != disparity.shape[2:]:
        raise ShapeError(
            f"image {tuple(image.shape)} and disparity {tuple(disparity.shape)} must share "
            "N, H and W"
        )


def sample_at_offset(
    image: torch.Tensor, offset_px: torch.Tensor, *, padding_mode: str = "zeros"
) -> tuple[torch.Tensor, torch.Tensor]:
    """Sample ``image`` at ``(x + offset_px(x, y), y)`` for every pixel, bilinearly.

    Args:
        image: ``(N, C, H, W)`` float tensor.
        offset_px: ``(N, 1, H, W)`` horizontal offset in pixels (positive = to the right).
        padding_mode: ``grid_sample`` padding for samples outside the image.

    Returns:
        ``(warped, valid)``: the ``(N, C, H, W)`` sampled image and a ``(N, 1, H, W)`` bool mask
        that is true where the sample position lies inside the source image.
    """
    _check_pair(image, offset_px)
    N, _, H, W = image.shape
    xs = torch.arange(W, device=image.device, dtype=image.dtype).view(1, 1, 1, W)
    ys = torch.arange(H, device=image.device, dtype=image.dtype).view(1, 1, H, 1)
    x_src = xs + offset_px.to(image.dtype)  # (N, 1, H, W)
    x_norm = 2.0 * x_src / max(W - 1, 1) - 1.0
    y_norm = (2.0 * ys / max(H - 1, 1) - 1.0).expand_as(x_norm)
    grid = torch.stack((x_norm[:, 0], y_norm[:, 0]), dim=-1)  # (N, H, W, 2)
    warped = F.grid_sample(
        image, grid, mode="bilinear", padding_mode=padding_mode, align_corners=True
    )
    valid = (x_src >= 0) & (x_src <= W - 1)
    return warped, valid


def warp_right_to_left(
    right: torch.Tensor, disparity_left: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Rebuild the left view from the right image: ``out(x) = right(x - D^l(x))``.

    Args:
        right: ``(N, C, H, W)`` right-view image.
        disparity_left: ``(N, 1, H, W)`` non-negative disparity on the left grid, pixels.

    Returns:
        ``(warped, valid)`` as in :func:`sample_at_offset`.

    Examples:
        >>> right = torch.arange(5.0).view(1, 1, 1, 5)
        >>> warp_right_to_left(right, torch.ones(1, 1, 1, 5))[0].flatten().tolist()
        [0.0, 0.0, 1.0, 2.0, 3.0]
    """
    return sample_at_offset(right, -disparity_left)


def warp_left_to_right(
    left: torch.Tensor, disparity_right: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Rebuild the right view from the left image: ``out(x) = left(x + D^r(x))``.

    Args:
        left: ``(N, C, H, W)`` left-view image.
        disparity_right: ``(N, 1, H, W)`` non-negative disparity on the right grid, pixels.

    Returns:
        ``(warped, valid)`` as in :func:`sample_at_offset`.
    """
    return sample_at_offset(left, disparity_right)


def left_right_consistency(
    disparity_left: torch.Tensor, disparity_right: torch.Tensor, threshold_px: float = 2.0
) -> torch.Tensor:
    """Non-occlusion mask on the left grid from the left-right check.

    A left pixel passes when ``|D^l(x) - D^r(x - D^l(x))| < threshold_px`` and its match lies
    inside the right image. Occluded pixels (seen by the left camera only) fail.

    Args:
        disparity_left: ``(N, 1, H, W)``.
        disparity_right: ``(N, 1, H, W)``.
        threshold_px: the check's threshold ``t`` (the paper uses 2).

    Returns:
        ``(N, 1, H, W)`` bool mask, true where the pixel is visible in both views.
    """
    right_on_left, valid = warp_right_to_left(disparity_right, disparity_left)
    return valid & ((disparity_left - right_on_left).abs() < threshold_px)
