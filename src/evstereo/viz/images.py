"""Image files and layouts: PNG writing and reading, 16-bit disparity PNGs, contact sheets.

Every file is written through :func:`evstereo.fileio.atomic_path` (encoded in memory, then
written to a temporary name and renamed), so a crash never leaves a half-written PNG.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from evstereo.errors import FormatError, ShapeError
from evstereo.fileio import write_bytes_atomic

DISPARITY_SCALE = 256.0
"""Disparity PNGs store ``round(256 d)`` in 16 bits, 0 = invalid (the DSEC convention)."""

MAX_PNG_DISPARITY = 65535 / DISPARITY_SCALE
"""The largest disparity a 16-bit PNG can hold, 255.996 px."""


def to_uint8(image: np.ndarray) -> np.ndarray:
    """An image as uint8: uint8 is kept, bool becomes 0/255, floats in ``[0, 1]`` are scaled by
    255 and rounded (values outside ``[0, 1]`` are clipped).

    Args:
        image: ``(H, W)`` or ``(H, W, 3)`` uint8, bool or float.

    Raises:
        ShapeError: another shape or dtype, or a float image with NaN or infinite values.
    """
    image = np.asarray(image)
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
        raise ShapeError(f"an image must be (H, W) or (H, W, 3), got shape {image.shape}")
    if image.dtype == np.uint8:
        return image
    if image.dtype == bool:
        return image.astype(np.uint8) * 255
    if image.dtype.kind == "f":
        if not np.all(np.isfinite(image)):
            raise ShapeError("a float image holds NaN or infinite values; replace them first")
        return np.rint(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)
    raise ShapeError(f"an image must be uint8, bool or float in [0, 1], got dtype {image.dtype}")


def _encode_png(image: np.ndarray) -> bytes:
    import cv2

    if image.ndim == 3:
        image = image[:, :, ::-1]  # RGB -> BGR for OpenCV
    ok, buffer = cv2.imencode(".png", np.ascontiguousarray(image))
    if not ok:  # pragma: no cover - OpenCV refuses only exotic inputs
        raise FormatError(f"OpenCV could not encode a {image.shape} {image.dtype} image as PNG")
    return buffer.tobytes()


def save_png(path: str | os.PathLike[str], image: np.ndarray) -> Path:
    """Write a gray or RGB image as PNG, atomically.

    Args:
        path: the file to write (parent folders are created).
        image: ``(H, W)`` gray or ``(H, W, 3)`` RGB; uint8, uint16 (written as 16-bit), bool,
            or float in ``[0, 1]`` (written as 8-bit, see :func:`to_uint8`).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        ShapeError: an unsupported shape or dtype, or non-finite floats.
    """
    image = np.asarray(image)
    if image.dtype != np.uint16:
        image = to_uint8(image)
    elif image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
        raise ShapeError(f"an image must be (H, W) or (H, W, 3), got shape {image.shape}")
    return write_bytes_atomic(path, _encode_png(image))


def read_png(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a PNG as it is stored: ``(H, W)`` gray or ``(H, W, 3)`` RGB, uint8 or uint16.

    Alpha channels are dropped.

    Raises:
        FormatError: the file is missing or is not an image OpenCV can decode.
    """
    import cv2

    path = Path(path)
    if not path.is_file():
        raise FormatError(f"no image file at {path}")
    data = np.fromfile(path, dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if image is None:
        raise FormatError(f"{path} is not a PNG (or other image) that OpenCV can decode")
    if image.ndim == 3:
        image = image[:, :, 2::-1] if image.shape[2] >= 3 else image[:, :, 0]
    return np.ascontiguousarray(image)


def write_disparity_png(path: str | os.PathLike[str], disparity: np.ndarray) -> Path:
    """Write a disparity map as a 16-bit PNG: value ``round(256 d)``, 0 = invalid (DSEC).

    Args:
        path: the file to write.
        disparity: ``(H, W)`` float disparity in pixels, in ``[0, 255.996]``; NaN (or infinite)
            = invalid. A valid disparity below ``1/512`` px would round to 0 and read back as
            invalid: it is stored as 1 (``1/256`` px) instead.

    Returns:
        ``path`` as a :class:`~pathlib.Path`. Reading it back with :func:`read_disparity_png`
        gives exactly ``round(256 d) / 256``.

    Raises:
        ShapeError: not 2-D, not real, or finite values outside ``[0, 255.996]``.
    """
    disparity = np.asarray(disparity)
    if disparity.ndim != 2 or disparity.dtype.kind not in "fiu":
        raise ShapeError(
            f"disparity must be a real (H, W) array, got shape {disparity.shape} "
            f"and dtype {disparity.dtype}"
        )
    values = disparity.astype(np.float64)
    valid = np.isfinite(values)
    if np.any(valid):
        low, high = values[valid].min(), values[valid].max()
        if low < 0 or high > MAX_PNG_DISPARITY:
            raise ShapeError(
                f"a 16-bit disparity PNG holds disparities in [0, {MAX_PNG_DISPARITY:.3f}] px, "
                f"got values in [{low:.3f}, {high:.3f}]"
            )
    encoded = np.zeros(disparity.shape, dtype=np.uint16)
    encoded[valid] = np.maximum(np.rint(values[valid] * DISPARITY_SCALE), 1).astype(np.uint16)
    return write_bytes_atomic(path, _encode_png(encoded))


def read_disparity_png(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a 16-bit disparity PNG (value / 256, 0 = invalid).

    Returns:
        ``(H, W)`` float32 disparity in pixels, NaN where the file holds 0.

    Raises:
        FormatError: missing, undecodable, or not a single-channel 16-bit PNG.
    """
    encoded = read_png(path)
    if encoded.dtype != np.uint16 or encoded.ndim != 2:
        raise FormatError(
            f"{path} must be a single-channel 16-bit PNG for disparity, got "
            f"{encoded.dtype} with shape {encoded.shape}"
        )
    disparity = encoded.astype(np.float32) / np.float32(DISPARITY_SCALE)
    disparity[encoded == 0] = np.nan
    return disparity


def contact_sheet(
    images: Sequence[np.ndarray],
    columns: int,
    *,
    pad_px: int = 2,
    background: int = 255,
) -> np.ndarray:
    """Tile images on a grid, row by row, each in the top-left of a cell of the largest size.

    Args:
        images: ``(H_i, W_i)`` or ``(H_i, W_i, 3)`` images, uint8 or float in ``[0, 1]`` (gray
            is shown as RGB).
        columns: cells per row, ``>= 1``.
        pad_px: gap between cells and around the sheet, pixels.
        background: gray level of the gaps and of the unused part of the cells.

    Returns:
        ``(rows (H + pad) + pad, columns' (W + pad) + pad, 3)`` uint8 with ``H``, ``W`` the
        largest image size, ``rows = ceil(n / columns)`` and ``columns' = min(columns, n)``.

    Raises:
        ShapeError: no images, or a bad image. ValueError: ``columns < 1`` or ``pad_px < 0``.

    Examples:
        >>> contact_sheet([np.zeros((2, 3)), np.ones((4, 1))], columns=2, pad_px=1).shape
        (6, 9, 3)
    """
    if columns < 1 or pad_px < 0:
        raise ValueError(f"columns must be >= 1 and pad_px >= 0, got {columns} and {pad_px}")
    if len(images) == 0:
        raise ShapeError("contact_sheet needs at least one image")
    tiles = [to_uint8(image) for image in images]
    tiles = [np.repeat(t[:, :, None], 3, axis=2) if t.ndim == 2 else t for t in tiles]
    cell_h = max(t.shape[0] for t in tiles)
    cell_w = max(t.shape[1] for t in tiles)
    cols = min(columns, len(tiles))
    rows = -(-len(tiles) // cols)
    sheet = np.full(
        (rows * (cell_h + pad_px) + pad_px, cols * (cell_w + pad_px) + pad_px, 3),
        background,
        dtype=np.uint8,
    )
    for i, tile in enumerate(tiles):
        top = pad_px + (i // cols) * (cell_h + pad_px)
        left = pad_px + (i % cols) * (cell_w + pad_px)
        sheet[top : top + tile.shape[0], left : left + tile.shape[1]] = tile
    return sheet
