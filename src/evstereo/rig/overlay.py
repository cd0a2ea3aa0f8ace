"""Check images for a rectified pair: both views side by side with horizontal epipolar lines."""

from __future__ import annotations

import numpy as np

from evstereo.errors import ShapeError
from evstereo.rig.event_maps import RectifiedEvents


def _to_rgb_u8(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image, dtype=np.float32)
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ShapeError(f"expected an (H, W) or (H, W, 3) image, got shape {image.shape}")
    return (np.clip(image, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def draw_events(background: np.ndarray, events: RectifiedEvents, *, dim: float = 0.5) -> np.ndarray:
    """``(H, W, 3)`` uint8: ``background`` (float ``(H, W)`` or ``(H, W, 3)`` in [0, 1]) dimmed,
    with ON events red and OFF events blue at their (rounded) rectified positions."""
    canvas = (_to_rgb_u8(background).astype(np.float32) * dim).astype(np.uint8)
    if canvas.shape[:2] != (events.height, events.width):
        raise ShapeError(
            f"background is {canvas.shape[0]}x{canvas.shape[1]}, the events' view "
            f"{events.height}x{events.width}"
        )
    x = np.rint(events.x).astype(np.int64)
    y = np.rint(events.y).astype(np.int64)
    on = events.p > 0
    canvas[y[on], x[on]] = (255, 40, 40)
    canvas[y[~on], x[~on]] = (40, 90, 255)
    return canvas


def epipolar_check_image(
    left: np.ndarray,
    events: RectifiedEvents,
    *,
    line_every_px: int = 24,
    right_background: np.ndarray | None = None,
) -> np.ndarray:
    """``(H, 2W, 3)`` uint8: the rectified left image beside the rectified events drawn over
    ``right_background`` (default the left image), with horizontal lines every
    ``line_every_px`` rows across both. On a good rectification a scene point sits on the same
    row in both halves, shifted left in the right half by its disparity.

    Args:
        left: ``(H, W)`` or ``(H, W, 3)`` float in [0, 1], the rectified left view.
        events: rectified events on the same ``H`` x ``W`` view.
    """
    left_rgb = _to_rgb_u8(left)
    right = draw_events(left if right_background is None else right_background, events)
    canvas = np.concatenate([left_rgb, right], axis=1)
    canvas[::line_every_px, :] = (0, 220, 0)
    canvas[:, left_rgb.shape[1]] = (255, 255, 255)
    return canvas


def encode_png(image: np.ndarray) -> bytes:
    """PNG bytes of an RGB ``(H, W, 3)`` uint8 or gray ``(H, W)`` uint8/uint16 image."""
    import cv2

    array = np.asarray(image)
    if array.ndim == 3:
        array = array[..., ::-1]  # RGB -> BGR
    ok, buffer = cv2.imencode(".png", np.ascontiguousarray(array))
    if not ok:
        raise ShapeError(
            f"cannot encode an image of shape {array.shape} and dtype {array.dtype} as PNG"
        )
    return buffer.tobytes()
