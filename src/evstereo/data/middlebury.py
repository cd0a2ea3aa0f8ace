"""Real stereo pairs with ground truth in the Middlebury layouts, read and rescaled.

Two layouts are recognised in a scene folder:

* the 2003 scenes (cones, teddy): ``im2.png`` (left), ``im6.png`` (right), ``disp2.png``
  (left-view disparity) and optionally ``disp6.png`` (right view); uint8, disparity =
  value / 4, 0 = unknown;
* tsukuba: ``tsukuba_l.png``, ``tsukuba_r.png``, ``tsukuba_gt.pgm`` (left view); uint8,
  disparity = value / 16, 0 = unknown border.

These pairs are evaluation data: real images with real disparity. Nothing in evstereo trains
on them.

Examples:
    >>> pair = read_middlebury("middlebury2003-cones")  # doctest: +SKIP
    >>> small = rescale_pair(pair, 160 / 450)  # doctest: +SKIP
    >>> small.left.shape, small.disparity_left.dtype  # doctest: +SKIP
    ((133, 160, 3), dtype('float32'))
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from evstereo.errors import ConfigError, FormatError, ShapeError

LAYOUTS: dict[str, tuple[str, str, str, str | None, float]] = {
    "middlebury2003": ("im2.png", "im6.png", "disp2.png", "disp6.png", 4.0),
    "tsukuba": ("tsukuba_l.png", "tsukuba_r.png", "tsukuba_gt.pgm", None, 16.0),
}
"""Layout name -> (left, right, left disparity, right disparity or None, value per pixel)."""


@dataclass(frozen=True)
class StereoPair:
    """A rectified real pair with ground truth.

    Attributes:
        name: the scene's name (its folder's name).
        left: ``(H, W, 3)`` float32 RGB in [0, 1], sRGB-encoded as stored.
        right: ``(H, W, 3)`` float32 RGB in [0, 1].
        disparity_left: ``(H, W)`` float32 pixels on the left grid, NaN unknown.
        disparity_right: ``(H, W)`` float32 on the right grid, NaN unknown; None when the
            layout has none.
    """

    name: str
    left: np.ndarray
    right: np.ndarray
    disparity_left: np.ndarray
    disparity_right: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return self.left.shape[0], self.left.shape[1]

    @property
    def max_disparity_px(self) -> float:
        """The largest known disparity, pixels."""
        return float(np.nanmax(self.disparity_left))


def detect_layout(folder: str | Path) -> str:
    """The name of the layout of ``folder`` (a key of :data:`LAYOUTS`).

    Raises:
        FormatError: the folder holds neither layout's files.
    """
    folder = Path(folder)
    for name, (left, right, disparity, _, _) in LAYOUTS.items():
        if all((folder / f).is_file() for f in (left, right, disparity)):
            return name
    expected = "; ".join(f"{k}: {v[0]}, {v[1]}, {v[2]}" for k, v in LAYOUTS.items())
    raise FormatError(f"{folder} is not a Middlebury scene folder (expected {expected})")


def _read_rgb(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise FormatError(f"{path} is not an image OpenCV can decode")
    return (image[:, :, ::-1].astype(np.float32) / 255.0).copy()


def _read_disparity(path: Path, scale: float) -> np.ndarray:
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None or raw.ndim != 2:
        raise FormatError(f"{path} is not a one-channel disparity image")
    disparity = raw.astype(np.float32) / np.float32(scale)
    disparity[raw == 0] = np.nan
    return disparity


def read_middlebury(folder: str | Path) -> StereoPair:
    """Read a scene folder in one of the :data:`LAYOUTS`.

    Raises:
        FormatError: unknown layout or unreadable files.
        ShapeError: images and disparity of different sizes.
    """
    folder = Path(folder)
    left_name, right_name, disp_name, disp_right_name, scale = LAYOUTS[detect_layout(folder)]
    left, right = _read_rgb(folder / left_name), _read_rgb(folder / right_name)
    disparity = _read_disparity(folder / disp_name, scale)
    disparity_right = None
    if disp_right_name is not None and (folder / disp_right_name).is_file():
        disparity_right = _read_disparity(folder / disp_right_name, scale)
    shapes = {left.shape[:2], right.shape[:2], disparity.shape}
    if disparity_right is not None:
        shapes.add(disparity_right.shape)
    if len(shapes) != 1:
        raise ShapeError(f"{folder}: the images and disparities differ in size: {sorted(shapes)}")
    return StereoPair(folder.name, left, right, disparity, disparity_right)


def _resize_disparity(disparity: np.ndarray, size_wh: tuple[int, int], factor: float) -> np.ndarray:
    # nearest keeps true values at depth edges, where averaging would invent disparities
    return cv2.resize(disparity, size_wh, interpolation=cv2.INTER_NEAREST) * np.float32(factor)


def rescale_pair(pair: StereoPair, factor: float) -> StereoPair:
    """The pair resized by ``factor`` (both sides, rounded to whole pixels), its disparities
    multiplied by the horizontal factor actually applied.

    Images are area-averaged (``INTER_AREA``) when shrinking, cubic when growing; disparities
    take the nearest sample, so no value between two depths is invented.

    Raises:
        ConfigError: ``factor`` not > 0, or a result under 8 pixels a side.
    """
    if not factor > 0:
        raise ConfigError(f"the scale factor must be > 0, got {factor}")
    H, W = pair.shape
    new_w, new_h = round(W * factor), round(H * factor)
    if min(new_w, new_h) < 8:
        raise ConfigError(f"scale {factor} makes {pair.name} {new_h}x{new_w} (HxW): too small")
    if (new_h, new_w) == (H, W):
        return pair
    interpolation = cv2.INTER_AREA if factor < 1 else cv2.INTER_CUBIC
    size = (new_w, new_h)
    fx = new_w / W

    def image(a: np.ndarray) -> np.ndarray:
        return np.clip(cv2.resize(a, size, interpolation=interpolation), 0.0, 1.0)

    right_disp = pair.disparity_right
    return replace(
        pair,
        left=image(pair.left),
        right=image(pair.right),
        disparity_left=_resize_disparity(pair.disparity_left, size, fx),
        disparity_right=None if right_disp is None else _resize_disparity(right_disp, size, fx),
    )
