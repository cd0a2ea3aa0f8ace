"""Low-level helpers on image tensors shared by training, prediction and evaluation."""

from __future__ import annotations

import numpy as np
import torch

LUMA_WEIGHTS = (0.299, 0.587, 0.114)
"""Rec. 601 weights turning an RGB frame into one gray channel."""


def to_gray(rgb: torch.Tensor) -> torch.Tensor:
    """``(3, H, W)`` (or ``(N, 3, H, W)``) RGB in [0, 1] to ``(1, H, W)`` (``(N, 1, H, W)``)
    luminance, float of the input's dtype.

    Examples:
        >>> to_gray(torch.ones(2, 3, 4, 5)).shape
        torch.Size([2, 1, 4, 5])
    """
    w = torch.tensor(LUMA_WEIGHTS, dtype=rgb.dtype, device=rgb.device).view(3, 1, 1)
    return (rgb * w).sum(dim=-3, keepdim=True)


def gray_of(rgb: np.ndarray) -> np.ndarray:
    """``(H, W, 3)`` RGB array to ``(H, W)`` float32 luminance (:data:`LUMA_WEIGHTS`), in the
    input's scale.

    Examples:
        >>> gray_of(np.ones((2, 3, 3))).tolist()[0]
        [1.0, 1.0, 1.0]
    """
    return (np.asarray(rgb, np.float32)[..., :3] @ np.asarray(LUMA_WEIGHTS, np.float32)).astype(
        np.float32
    )
