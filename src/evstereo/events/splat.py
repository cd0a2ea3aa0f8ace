"""Events at real-valued positions splatted with bilinear weights into representations.

Rectification, undistortion and disparity warps move events to sub-pixel positions. Rounding
each to a whole pixel leaves pixels that no position rounds to whenever the map magnifies (a
curved grid of empty lines on a magnifying rectification). Splatting instead gives an event at
``(x, y)`` to its four neighbouring pixels ``(⌊x⌋ + i, ⌊y⌋ + j)``, ``i, j`` in {0, 1}, with the
weights ``(1 - fx)(1 - fy)``, ``fx (1 - fy)``, ``(1 - fx) fy`` and ``fx fy`` (``fx = x - ⌊x⌋``,
``fy = y - ⌊y⌋``). The weights of an event sum to 1, so the total mass is kept; at whole-pixel
positions the result is exactly that of :func:`~evstereo.events.representations.to_voxel_grid`
and :func:`~evstereo.events.representations.to_count_image`.

Positions are in pixels with pixel centres at whole numbers; a position may lie half a pixel
beyond the outermost centres (``-0.5 <= x <= W - 0.5``: the pixels' own area, where rounding
would still keep it) and is then moved onto the border pixel's centre, so no weight is lost.

Glossary: ``E`` events, ``B`` time bins, ``H``, ``W`` rows and columns of the view.
"""

from __future__ import annotations

import numpy as np

from evstereo.errors import EmptyWindowError, EventsError
from evstereo.events.representations import (
    _accumulate_time_bilinear,
    _check_num_bins,
    _finish,
    _time_window,
)


def _checked_positions(
    x: np.ndarray, y: np.ndarray, p: np.ndarray, height: int, width: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(E,)`` float64 columns and rows, checked and clamped onto the pixel centres."""
    n = len(p)
    if not (x.shape == y.shape == p.shape == (n,)):
        raise EventsError(
            f"x, y, p must be 1-D of one length, got shapes {x.shape}, {y.shape}, {p.shape}"
        )
    if height <= 0 or width <= 0:
        raise EventsError(f"the view must have a positive size, got HxW {height}x{width}")
    out = []
    for name, values, size in (("x", x, width), ("y", y, height)):
        if values.dtype.kind not in "iuf":
            raise EventsError(f"{name} must be numeric, got dtype {values.dtype}")
        values = values.astype(np.float64)
        if n and (
            not np.all(np.isfinite(values)) or values.min() < -0.5 or values.max() > size - 0.5
        ):
            raise EventsError(
                f"{name} must be finite and lie in [-0.5, {size - 0.5}] (the view's pixels), "
                f"got [{values.min()}, {values.max()}]; drop the events outside the view first"
            )
        out.append(np.clip(values, 0.0, size - 1.0))
    return out[0], out[1]


def _corners(
    x: np.ndarray, y: np.ndarray, weight: np.ndarray, height: int, width: int
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The four ``(column, row, weight)`` shares of each event, ``(E,)`` arrays each; shares
    whose weights are all zero (every event at a whole position) are left out."""
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    left, top = x0.astype(np.intp), y0.astype(np.intp)
    # The neighbour beyond the last column (row) only ever gets weight 0: keep it in the view.
    right, bottom = np.minimum(left + 1, width - 1), np.minimum(top + 1, height - 1)
    shares = [
        (left, top, weight * ((1.0 - fx) * (1.0 - fy))),
        (right, top, weight * (fx * (1.0 - fy))),
        (left, bottom, weight * ((1.0 - fx) * fy)),
        (right, bottom, weight * (fx * fy)),
    ]
    return [shares[0]] + [s for s in shares[1:] if np.any(s[2])]


def splat_voxel_grid(
    x: np.ndarray,
    y: np.ndarray,
    t: np.ndarray,
    p: np.ndarray,
    num_bins: int,
    height: int,
    width: int,
    *,
    normalize: bool = True,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    allow_empty: bool = False,
) -> np.ndarray:
    """E2VID voxel grid of events at real-valued positions, bilinear in time *and* space.

    Args:
        x, y: ``(E,)`` columns and rows, pixels (float or integer), in ``[-0.5, W - 0.5]`` and
            ``[-0.5, H - 0.5]``; for instance :class:`evstereo.rig.RectifiedEvents` ``x, y``.
        t: ``(E,)`` integer microseconds, non-decreasing.
        p: ``(E,)`` polarity: positive = ON, zero or negative = OFF.
        num_bins, normalize, t_start_us, t_end_us, allow_empty: as in
            :func:`~evstereo.events.representations.to_voxel_grid`.
        height, width: the view's ``H`` and ``W``.

    Returns:
        ``(B, H, W)`` float32. With whole-pixel positions, exactly ``to_voxel_grid`` of the
        same events.

    Raises:
        ConfigError: ``num_bins < 1``.
        EventsError: lengths differ, times unsorted, positions outside the view, events outside
            the given window.
        EmptyWindowError: no events and ``allow_empty`` is false.

    Examples:
        >>> splat_voxel_grid([0.25], [0.0], [0], [1], 1, 1, 2, normalize=False).tolist()
        [[[0.75, 0.25]]]
    """
    num_bins = _check_num_bins(num_bins)
    x, y, t, p = (np.asarray(a) for a in (x, y, t, p))
    if t.shape != p.shape:
        raise EventsError(f"t and p must have one shape, got {t.shape} and {p.shape}")
    xf, yf = _checked_positions(x, y, p, int(height), int(width))
    if len(t) == 0:
        if not allow_empty:
            raise EmptyWindowError("a voxel grid of no events; pass allow_empty=True to get zeros")
        return np.zeros((num_bins, height, width), dtype=np.float32)
    t = t.astype(np.int64, copy=False)
    if np.any(t[1:] < t[:-1]):
        raise EventsError("event times must be sorted (non-decreasing) for a voxel grid")
    t0, t1 = _time_window(int(t[0]), int(t[-1]), t_start_us, t_end_us)
    signed = np.where(p > 0, 1.0, -1.0)  # (E,) ±1
    grid = None
    for cols, rows, weight in _corners(xf, yf, signed, height, width):
        part = _accumulate_time_bilinear(
            cols, rows, weight, t, t0, t1 - t0, num_bins, height, width
        )
        grid = part if grid is None else grid + part
    return _finish(grid.reshape(num_bins, height, width), normalize)


def splat_count_image(
    x: np.ndarray, y: np.ndarray, p: np.ndarray, height: int, width: int
) -> np.ndarray:
    """Per-pixel event counts by polarity, each event split bilinearly between four pixels.

    Args:
        x, y: ``(E,)`` columns and rows as in :func:`splat_voxel_grid`.
        p: ``(E,)`` polarity: positive = ON, zero or negative = OFF.
        height, width: the view's ``H`` and ``W``.

    Returns:
        ``(2, H, W)`` float32: channel 0 ON, channel 1 OFF (fractional counts; the sum of a
        channel is its number of events). With whole-pixel positions, exactly
        :func:`~evstereo.events.representations.to_count_image`.

    Examples:
        >>> splat_count_image([0.5, 1.0], [0.0, 0.0], [1, -1], 1, 2)[:, 0].tolist()
        [[0.5, 0.5], [0.0, 1.0]]
    """
    x, y, p = (np.asarray(a) for a in (x, y, p))
    xf, yf = _checked_positions(x, y, p, int(height), int(width))
    num_pixels = height * width
    off = np.where(p > 0, 0, num_pixels)  # (E,) channel offset
    counts = np.zeros(2 * num_pixels, dtype=np.float64)
    for cols, rows, weight in _corners(xf, yf, np.ones(len(p)), height, width):
        index = rows * width + cols + off  # (E,) flat index into (2, H, W)
        counts += np.bincount(index, weights=weight, minlength=2 * num_pixels)
    return counts.reshape(2, height, width).astype(np.float32)
