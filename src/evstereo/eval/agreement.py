"""Sparse disparity labels kept where several estimates agree.

A classical matcher's match on one event window can be wrong and still pass its own checks;
matches of the same frame from several windows (of other lengths, or the windows before it)
that land within a pixel of each other are far more often right. Used for the proxy labels of
``evstereo adapt`` (windows of several lengths) and the hints of ``<model>+guided`` (the
model's window and those before it).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def agreeing_labels(labels: Sequence[np.ndarray], tolerance_px: float) -> np.ndarray:
    """One frame's proxy labels kept where every window's label exists and all lie within
    ``tolerance_px`` of each other: their median there, NaN elsewhere.

    Args:
        labels: ``(H, W)`` float labels of one frame's windows, NaN where a matcher found none.
        tolerance_px: the largest spread (max - min) kept, pixels.

    Returns:
        ``(H, W)`` float32.

    Examples:
        >>> a = np.array([[1.0, 2.0, np.nan]])
        >>> agreeing_labels([a, np.array([[1.5, 4.0, 3.0]])], 1.0).tolist()
        [[1.25, nan, nan]]
    """
    stack = np.stack([np.asarray(x, np.float32) for x in labels])
    complete = np.isfinite(stack).all(axis=0)
    filled = np.where(np.isfinite(stack), stack, 0.0)
    spread = filled.max(axis=0) - filled.min(axis=0)
    keep = complete & (spread <= tolerance_px)
    return np.where(keep, np.median(filled, axis=0), np.nan).astype(np.float32)


__all__ = ["agreeing_labels"]
