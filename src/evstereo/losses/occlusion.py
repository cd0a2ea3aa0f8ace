"""Non-occlusion masks of both views from the left-right disparity check."""

from __future__ import annotations

import torch

from evstereo.geometry import left_right_consistency, warp_left_to_right
from evstereo.losses._checks import check_disparity, check_same_grid


@torch.no_grad()
def occlusion_mask(
    disparity_left: torch.Tensor, disparity_right: torch.Tensor, threshold_px: float = 2.0
) -> tuple[torch.Tensor, torch.Tensor]:
    """Visibility masks ``(M^l, M^r)`` from the left-right check; no gradient flows.

    M^l(x) = [ |D^l(x) - D^r(x - D^l(x))| < t ] and [ x - D^l(x) inside the right image ]
    M^r(x) = [ |D^r(x) - D^l(x + D^r(x))| < t ] and [ x + D^r(x) inside the left image ]

    A pixel fails (is treated as occluded or out of view) when its match leaves the other
    image or the two disparities disagree by ``t`` pixels or more. Sampling is bilinear.

    Args:
        disparity_left: ``(N, 1, H, W)`` ``D^l`` in pixels.
        disparity_right: ``(N, 1, H, W)`` ``D^r`` in pixels.
        threshold_px: the check's threshold ``t`` (2 in the paper).

    Returns:
        ``(M^l, M^r)``, two ``(N, 1, H, W)`` bool masks, true where the pixel is visible in
        both views (name kept from the paper's "occlusion mask" M; true = keep).

    Examples:
        >>> d = torch.ones(1, 1, 2, 4)
        >>> m_left, m_right = occlusion_mask(d, d)
        >>> m_left[0, 0, 0].tolist(), m_right[0, 0, 0].tolist()
        ([False, True, True, True], [True, True, True, False])
    """
    check_disparity(disparity_left, "disparity_left")
    check_disparity(disparity_right, "disparity_right")
    check_same_grid(disparity_left, disparity_right, "disparity_left", "disparity_right")
    d_left = disparity_left.detach()
    d_right = disparity_right.detach()
    mask_left = left_right_consistency(d_left, d_right, threshold_px)
    left_on_right, valid = warp_left_to_right(d_left, d_right)
    mask_right = valid & ((d_right - left_on_right).abs() < threshold_px)
    return mask_left, mask_right
