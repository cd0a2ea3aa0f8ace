"""Pictures of events: polarity images and voxel grids.

Colours: ON (+1) red, OFF (-1) blue, on white or over a gray image.
"""

from __future__ import annotations

import numpy as np

from evstereo.errors import ShapeError
from evstereo.events.container import Events
from evstereo.viz.images import to_uint8

ON_RGB = (255, 0, 0)
OFF_RGB = (0, 0, 255)


def _background_rgb(background: np.ndarray | None, height: int, width: int) -> np.ndarray:
    if background is None:
        return np.full((height, width, 3), 255, dtype=np.uint8)
    image = to_uint8(background)
    if image.shape[:2] != (height, width):
        raise ShapeError(
            f"background must be ({height}, {width}) or ({height}, {width}, 3), "
            f"got shape {image.shape}"
        )
    if image.ndim == 2:
        return np.repeat(image[:, :, None], 3, axis=2)
    return image.copy()


def render_events(
    events: Events,
    height: int | None = None,
    width: int | None = None,
    background: np.ndarray | None = None,
) -> np.ndarray:
    """Draw events: a pixel whose polarities sum to more than 0 is red, less than 0 blue.

    Pixels without events, or whose ON and OFF events cancel, show the background.

    Args:
        events: ``E`` events.
        height, width: image size; default the sensor's. Events outside are left out.
        background: ``(H, W)`` gray or ``(H, W, 3)`` RGB image (uint8 or float in ``[0, 1]``)
            to draw on; default white.

    Returns:
        ``(H, W, 3)`` uint8 RGB.

    Examples:
        >>> ev = Events(x=[0, 1], y=[0, 0], t=[0, 1], p=[1, -1], height=1, width=3)
        >>> render_events(ev).tolist()
        [[[255, 0, 0], [0, 0, 255], [255, 255, 255]]]
    """
    H = events.height if height is None else int(height)
    W = events.width if width is None else int(width)
    if H < 1 or W < 1:
        raise ShapeError(f"image size must be positive, got {H}x{W}")
    image = _background_rgb(background, H, W)
    inside = (events.x < W) & (events.y < H)
    index = np.multiply(events.y[inside], W, dtype=np.intp)
    index += events.x[inside]
    net = np.bincount(index, weights=events.p[inside], minlength=H * W).reshape(H, W)
    image[net > 0] = ON_RGB
    image[net < 0] = OFF_RGB
    return image


def signed_to_rgb(values: np.ndarray, scale: float) -> np.ndarray:
    """Diverging colours: ``+scale`` and above red, ``-scale`` and below blue, 0 white.

    Args:
        values: ``(H, W)`` real array.
        scale: the magnitude shown fully saturated, ``> 0``.

    Returns:
        ``(H, W, 3)`` uint8.
    """
    level = np.clip(np.asarray(values, dtype=np.float64) / scale, -1.0, 1.0)
    fade = np.rint(255.0 * (1.0 - np.abs(level))).astype(np.uint8)  # (H, W)
    full = np.full_like(fade, 255)
    red = np.where(level < 0, fade, full)
    blue = np.where(level > 0, fade, full)
    return np.stack((red, fade, blue), axis=-1)


def voxel_to_image(
    voxel: np.ndarray,
    *,
    mode: str = "bins",
    scale: float | None = None,
    gap_px: int = 1,
) -> np.ndarray:
    """Picture of a voxel grid in diverging colours (red positive, blue negative, white 0).

    Args:
        voxel: ``(B, H, W)`` float grid (numpy).
        mode: ``"bins"`` puts the ``B`` bins side by side, oldest on the left, separated by
            ``gap_px`` gray columns; ``"sum"`` shows the signed sum over the bins.
        scale: the magnitude drawn fully saturated; by default the 99th percentile of the
            non-zero magnitudes (of the sum in ``"sum"`` mode), shared by all bins, so that a
            few outliers do not wash the picture out.

    Returns:
        ``(H, B W + (B - 1) gap_px, 3)`` uint8 for ``"bins"``; ``(H, W, 3)`` for ``"sum"``.

    Raises:
        ShapeError: ``voxel`` is not 3-D. ValueError: an unknown mode or a scale ``<= 0``.

    Examples:
        >>> voxel_to_image(np.zeros((5, 4, 6), np.float32)).shape
        (4, 34, 3)
    """
    voxel = np.asarray(voxel)
    if voxel.ndim != 3:
        raise ShapeError(f"voxel must be (B, H, W), got shape {voxel.shape}")
    if mode not in ("bins", "sum"):
        raise ValueError(f"mode must be one of ['bins', 'sum'], got {mode!r}")
    values = voxel.sum(axis=0, keepdims=True) if mode == "sum" else voxel
    values = np.nan_to_num(values.astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    if scale is None:
        magnitudes = np.abs(values[values != 0])
        scale = float(np.percentile(magnitudes, 99)) if magnitudes.size else 1.0
    if not scale > 0:
        raise ValueError(f"scale must be > 0, got {scale}")
    B, H, W = values.shape
    out = np.full((H, B * W + (B - 1) * gap_px, 3), 128, dtype=np.uint8)
    for k in range(B):  # one tile per bin
        left = k * (W + gap_px)
        out[:, left : left + W] = signed_to_rgb(values[k], scale)
    return out
