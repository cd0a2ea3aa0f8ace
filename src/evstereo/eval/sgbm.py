"""The classical anchor: OpenCV's semi-global block matching on 8-bit images.

:class:`SgbmMatcher` matches a left gray image against a right 8-bit image, whatever the right
modality was turned into (the right sensor's gray frame, the signed voxel sum, a
reconstruction). Its parameters:

* ``numDisparities`` = the smallest multiple of 16 covering ``max_disp_px`` (at least 16),
  ``minDisparity`` 0;
* ``blockSize`` 5, ``P1 = 8 * blockSize^2``, ``P2 = 32 * blockSize^2`` (one channel);
* ``uniquenessRatio`` 10, ``speckleWindowSize`` 100, ``speckleRange`` 2, ``disp12MaxDiff`` 1,
  ``preFilterCap`` 63, mode ``STEREO_SGBM_MODE_SGBM_3WAY``.

Both images are histogram-equalised first (a knowledge-free way to undo any monotonic difference
of photometric response between the two sensors) and padded on the left by ``numDisparities``
columns (border replicated), so that the left border of the view is matched too; the padding is
cropped off afterwards.

Invalid outputs (OpenCV's negative value: no unique match, left-right check or speckle filter)
are NaN in :meth:`SgbmMatcher.match`; :func:`fill_invalid_horizontal` fills them from the row,
taking the smaller of the nearest valid disparities to the left and right (the background, the
usual guess for occlusions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from evstereo.errors import ConfigError, ShapeError

SGBM_DEFAULT_MAX_DISP_PX = 48
"""The default search range: the CPU presets' ``max_disp_px`` of the stereo nets."""


def to_gray_uint8(image: np.ndarray) -> np.ndarray:
    """An intensity image as ``(H, W)`` uint8 gray.

    Args:
        image: ``(H, W)`` or ``(H, W, 3)`` RGB; uint8 (kept), or float in [0, 1] (clipped).
            RGB becomes Rec. 601 luminance.

    Raises:
        ShapeError: another shape, or a float image with NaN or infinite values.
    """
    image = np.asarray(image)
    if image.ndim == 3 and image.shape[2] == 3:
        weights = np.array([0.299, 0.587, 0.114], np.float64)
        scale = 1.0 if image.dtype == np.uint8 else 255.0
        gray = (image.astype(np.float64) * weights).sum(axis=2) * scale
    elif image.ndim == 2:
        gray = image.astype(np.float64) * (1.0 if image.dtype == np.uint8 else 255.0)
    else:
        raise ShapeError(f"an image must be (H, W) or (H, W, 3), got shape {image.shape}")
    if not np.all(np.isfinite(gray)):
        raise ShapeError("the image holds NaN or infinite values")
    return np.rint(np.clip(gray, 0.0, 255.0)).astype(np.uint8)


def signed_sum_uint8(voxel: np.ndarray, quantile: float = 0.99) -> np.ndarray:
    """The voxel grid's signed sum over time as an 8-bit image: the "no-reconstruction" input.

    ``s = sum_b voxel[b]``; ``128 + 127 * clip(s / q, -1, 1)`` with ``q`` the ``quantile`` of
    ``|s|`` over the non-zero cells (no event = mid gray).

    Args:
        voxel: ``(B, H, W)`` float voxel grid.
        quantile: the quantile of ``|s|`` that maps to black and white.

    Returns:
        ``(H, W)`` uint8.
    """
    voxel = np.asarray(voxel, np.float64)
    if voxel.ndim != 3:
        raise ShapeError(f"a voxel grid must be (B, H, W), got shape {voxel.shape}")
    total = voxel.sum(axis=0)  # (H, W)
    magnitude = np.abs(total[total != 0])
    q = float(np.quantile(magnitude, quantile)) if magnitude.size else 1.0
    q = q if q > 0 else 1.0
    return np.rint(128.0 + 127.0 * np.clip(total / q, -1.0, 1.0)).astype(np.uint8)


def fill_invalid_horizontal(disparity: np.ndarray) -> np.ndarray:
    """Fill NaN pixels along each row with the smaller of the nearest valid values on the left
    and on the right (one side only at a row's ends; 0 in a row without any valid pixel).

    Args:
        disparity: ``(H, W)`` float disparity, NaN invalid.

    Returns:
        ``(H, W)`` float32 without NaN.

    Examples:
        >>> fill_invalid_horizontal(np.array([[np.nan, 4.0, np.nan, 2.0, np.nan]])).tolist()
        [[4.0, 4.0, 2.0, 2.0, 2.0]]
    """
    d = np.asarray(disparity, np.float32)
    if d.ndim != 2:
        raise ShapeError(f"disparity must be (H, W), got shape {d.shape}")
    H, W = d.shape
    valid = np.isfinite(d)
    cols = np.broadcast_to(np.arange(W), (H, W))
    # index of the nearest valid pixel at or before each column (-1 none), and at or after (W none)
    before = np.maximum.accumulate(np.where(valid, cols, -1), axis=1)
    after = np.minimum.accumulate(np.where(valid, cols, W)[:, ::-1], axis=1)[:, ::-1]
    padded = np.concatenate([d, np.full((H, 1), np.nan, np.float32)], axis=1)  # W = missing
    rows = np.arange(H)[:, None]
    left_val = padded[rows, np.where(before >= 0, before, W)]
    right_val = padded[rows, after]
    filled = np.fmin(left_val, right_val)  # fmin ignores a NaN side
    out = np.where(valid, d, filled)
    return np.nan_to_num(out, nan=0.0).astype(np.float32)


@dataclass(frozen=True)
class SgbmMatcher:
    """OpenCV StereoSGBM with the parameters of the module docstring.

    Attributes:
        max_disp_px: the disparity search range, pixels (rounded up to a multiple of 16).
        block_size: odd matching block side.
        uniqueness_ratio, speckle_window_size, speckle_range, disp12_max_diff, pre_filter_cap:
            OpenCV's parameters of the same names.
        equalize: histogram-equalise both images first.
        fill: fill invalid pixels with :func:`fill_invalid_horizontal` in :meth:`predict`.
    """

    max_disp_px: float = SGBM_DEFAULT_MAX_DISP_PX
    block_size: int = 5
    uniqueness_ratio: int = 10
    speckle_window_size: int = 100
    speckle_range: int = 2
    disp12_max_diff: int = 1
    pre_filter_cap: int = 63
    equalize: bool = True
    fill: bool = True

    def __post_init__(self) -> None:
        if not self.max_disp_px > 0:
            raise ConfigError(f"max_disp_px must be > 0, got {self.max_disp_px}")
        if self.block_size < 1 or self.block_size % 2 == 0:
            raise ConfigError(f"block_size must be odd and >= 1, got {self.block_size}")

    @property
    def num_disparities(self) -> int:
        """``numDisparities``: the smallest multiple of 16 >= ``max_disp_px`` (>= 16)."""
        return max(16, 16 * math.ceil(self.max_disp_px / 16))

    def params(self) -> dict[str, int | str | bool]:
        """The OpenCV parameters, for reports."""
        bs = self.block_size
        return {
            "minDisparity": 0,
            "numDisparities": self.num_disparities,
            "blockSize": bs,
            "P1": 8 * bs * bs,
            "P2": 32 * bs * bs,
            "disp12MaxDiff": self.disp12_max_diff,
            "uniquenessRatio": self.uniqueness_ratio,
            "speckleWindowSize": self.speckle_window_size,
            "speckleRange": self.speckle_range,
            "preFilterCap": self.pre_filter_cap,
            "mode": "SGBM_3WAY",
            "equalize_histograms": self.equalize,
            "left_padding_px": self.num_disparities,
            "invalid": "filled_horizontal" if self.fill else "nan",
        }

    def _create(self):  # noqa: ANN202 - an OpenCV object
        import cv2

        p = self.params()
        return cv2.StereoSGBM_create(
            minDisparity=0,
            numDisparities=int(p["numDisparities"]),
            blockSize=self.block_size,
            P1=int(p["P1"]),
            P2=int(p["P2"]),
            disp12MaxDiff=self.disp12_max_diff,
            uniquenessRatio=self.uniqueness_ratio,
            speckleWindowSize=self.speckle_window_size,
            speckleRange=self.speckle_range,
            preFilterCap=self.pre_filter_cap,
            mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY,
        )

    def match(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """Raw SGBM disparity of a rectified pair.

        Args:
            left: ``(H, W)`` or ``(H, W, 3)`` left image (uint8, or float in [0, 1]).
            right: the right view in the same form, same ``H`` and ``W``.

        Returns:
            ``(H, W)`` float32 left-view disparity in pixels, NaN where SGBM found none.

        Raises:
            ShapeError: images of different sizes or unsupported shapes.
        """
        import cv2

        left8, right8 = to_gray_uint8(left), to_gray_uint8(right)
        if left8.shape != right8.shape:
            raise ShapeError(
                f"left {left8.shape} and right {right8.shape} images must have one size"
            )
        if self.equalize:
            left8, right8 = cv2.equalizeHist(left8), cv2.equalizeHist(right8)
        pad = self.num_disparities
        left_p = cv2.copyMakeBorder(left8, 0, 0, pad, 0, cv2.BORDER_REPLICATE)
        right_p = cv2.copyMakeBorder(right8, 0, 0, pad, 0, cv2.BORDER_REPLICATE)
        raw = self._create().compute(left_p, right_p)[:, pad:]  # int16, 16 * disparity
        disparity = raw.astype(np.float32) / 16.0
        disparity[raw < 0] = np.nan
        return disparity

    def predict(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """:meth:`match`, with invalid pixels filled when ``fill`` (NaN left otherwise)."""
        disparity = self.match(left, right)
        return fill_invalid_horizontal(disparity) if self.fill else disparity
