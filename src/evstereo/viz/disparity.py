"""Colour pictures of disparity maps."""

from __future__ import annotations

import numpy as np

from evstereo.errors import ShapeError

INVALID_RGB = (0, 0, 0)


def _lookup_table(cmap: str) -> np.ndarray:
    """``(256, 3)`` uint8 colours of a matplotlib colour map."""
    import matplotlib

    try:
        colormap = matplotlib.colormaps[cmap]
    except KeyError:
        known = sorted(name for name in matplotlib.colormaps if not name.endswith("_r"))
        raise ValueError(
            f"unknown colour map {cmap!r}; known ones include {', '.join(known[:12])}, ... "
            "(see matplotlib.colormaps)"
        ) from None
    return np.rint(colormap(np.linspace(0.0, 1.0, 256))[:, :3] * 255.0).astype(np.uint8)


def colorize_disparity(
    disparity: np.ndarray, max_disp: float | None = None, cmap: str = "magma"
) -> np.ndarray:
    """Map disparity to colour: 0 at the colour map's start, ``max_disp`` at its end.

    Args:
        disparity: ``(H, W)`` float disparity in pixels; NaN or infinite = invalid.
        max_disp: the disparity drawn with the last colour (larger ones are clipped); by
            default the largest valid value (1 when there is none or it is 0).
        cmap: a matplotlib colour map name.

    Returns:
        ``(H, W, 3)`` uint8 RGB, black where the disparity is invalid.

    Raises:
        ShapeError: ``disparity`` is not 2-D. ValueError: ``max_disp <= 0`` or an unknown cmap.

    Examples:
        >>> colorize_disparity(np.array([[0.0, np.nan, 4.0]]), cmap="gray").tolist()
        [[[0, 0, 0], [0, 0, 0], [255, 255, 255]]]
    """
    disparity = np.asarray(disparity, dtype=np.float64)
    if disparity.ndim != 2:
        raise ShapeError(f"disparity must be (H, W), got shape {disparity.shape}")
    valid = np.isfinite(disparity)
    if max_disp is None:
        max_disp = float(disparity[valid].max()) if valid.any() else 1.0
        max_disp = max_disp if max_disp > 0 else 1.0
    if not max_disp > 0:
        raise ValueError(f"max_disp must be > 0, got {max_disp}")
    table = _lookup_table(cmap)
    level = np.clip(np.where(valid, disparity, 0.0) / max_disp, 0.0, 1.0)
    image = table[np.rint(level * 255.0).astype(np.intp)]  # (H, W, 3)
    image[~valid] = INVALID_RGB
    return image
