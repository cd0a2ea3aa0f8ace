"""Warping events from the right (event) view into the left (intensity) view by disparity.

Sign convention (``docs/conventions.md``): a point at column ``x_r`` of the right view is at
``x_l = x_r + D^r(y, x_r)`` in the left view, with ``D^r`` the disparity on the right grid. Rows
do not change (rectified rig). Each event keeps its row, time and polarity; only its column moves.

Sub-pixel disparity. ``x_l`` is real-valued. :func:`warp_by_disparity` returns integer events
and rounds ``x_l`` to a pixel (``rounding="nearest"``: ``⌊x_l + 1/2⌋``, halves go right;
``"floor"``; ``"ceil"``). :func:`warp_by_disparity_subpixel` keeps ``x_l`` real-valued, for
bilinear splatting into a representation (``voxel_grid_from_arrays`` accepts float columns).

Events are dropped when their disparity is NaN or infinite (invalid), or when they land outside
the target sensor: with rounding, outside ``[0, W)`` after rounding; sub-pixel, outside
``[0, W - 1]`` (so both splatting neighbours exist, matching the valid region of
:func:`evstereo.geometry.warp_left_to_right`). The survivors keep their order, so the stream
stays sorted by time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evstereo.errors import EventsError, ShapeError
from evstereo.events.container import Events, _trusted

ROUNDINGS = ("nearest", "floor", "ceil")
"""The accepted ``rounding`` modes of :func:`warp_by_disparity`."""


@dataclass(frozen=True, eq=False)
class SubpixelEvents:
    """Events with real-valued columns, as produced by :func:`warp_by_disparity_subpixel`.

    Attributes:
        x: ``(E,)`` float64 columns in ``[0, W - 1]``.
        y: ``(E,)`` uint16 rows in ``[0, H)``.
        t: ``(E,)`` int64 microseconds, non-decreasing.
        p: ``(E,)`` int8 polarity in {-1, +1}.
        index: ``(E,)`` int64 position of each event in the source stream.
        height, width: the target sensor's size.
    """

    x: np.ndarray
    y: np.ndarray
    t: np.ndarray
    p: np.ndarray
    index: np.ndarray
    height: int
    width: int

    def __len__(self) -> int:
        return len(self.t)


def _target_size(events: Events, height: int | None, width: int | None) -> tuple[int, int]:
    H = events.height if height is None else int(height)
    W = events.width if width is None else int(width)
    if not (0 < H <= 65535 and 0 < W <= 65535):
        raise EventsError(f"target sensor size must be in 1..65535, got height={H}, width={W}")
    return H, W


def _lookup(events: Events, disparity_right: np.ndarray) -> np.ndarray:
    """``D^r(y, x_r)`` of every event, float64 ``(E,)`` (NaN where invalid)."""
    if not isinstance(events, Events):
        raise EventsError(f"warp_by_disparity takes an Events, got {type(events).__name__}")
    disparity = np.asarray(disparity_right)
    if disparity.shape != events.sensor_size:
        raise ShapeError(
            f"disparity_right must have the source sensor's shape (H, W) = {events.sensor_size}, "
            f"got {disparity.shape}"
        )
    if disparity.dtype.kind not in "fiu":
        raise ShapeError(f"disparity_right must be a real array, got dtype {disparity.dtype}")
    return disparity[events.y, events.x].astype(np.float64, copy=False)


def warp_by_disparity(
    events: Events,
    disparity_right: np.ndarray,
    *,
    rounding: str = "nearest",
    height: int | None = None,
    width: int | None = None,
) -> Events:
    """Move right-view events into the left view: ``x_l = round(x_r + D^r(y, x_r))``.

    Args:
        events: right-view events on an ``H`` x ``W`` sensor.
        disparity_right: ``(H, W)`` float disparity on the right grid, pixels; NaN = invalid.
        rounding: ``"nearest"`` (``⌊x + 1/2⌋``), ``"floor"`` or ``"ceil"``.
        height, width: the target (left) sensor size; default the source's.

    Returns:
        The ``E' <= E`` surviving events on the target sensor, in their original order, with
        ``t``, ``p`` and ``y`` unchanged.

    Raises:
        ShapeError: ``disparity_right`` is not ``(H, W)``.
        ValueError: an unknown ``rounding`` (the message lists the known ones).

    Examples:
        >>> ev = Events(x=[0, 1, 2], y=[0, 0, 0], t=[0, 1, 2], p=[1, -1, 1], height=1, width=4)
        >>> warp_by_disparity(ev, np.array([[1.0, 1.4, 1.6, 0.0]])).x.tolist()
        [1, 2]
    """
    if rounding not in ROUNDINGS:
        raise ValueError(f"rounding must be one of {list(ROUNDINGS)}, got {rounding!r}")
    H, W = _target_size(events, height, width)
    x_left = events.x + _lookup(events, disparity_right)  # (E,) float64, NaN where invalid
    if rounding == "nearest":
        x_left = np.floor(x_left + 0.5)
    elif rounding == "floor":
        x_left = np.floor(x_left)
    else:
        x_left = np.ceil(x_left)
    with np.errstate(invalid="ignore"):
        keep = (x_left >= 0) & (x_left < W)  # False for NaN
    if H < events.height:
        keep &= events.y < H
    return _trusted(
        x_left[keep].astype(np.uint16),
        events.y[keep],
        events.t[keep],
        events.p[keep],
        H,
        W,
    )


def warp_by_disparity_subpixel(
    events: Events,
    disparity_right: np.ndarray,
    *,
    height: int | None = None,
    width: int | None = None,
) -> SubpixelEvents:
    """Move right-view events into the left view keeping real-valued columns.

    Args:
        events: right-view events on an ``H`` x ``W`` sensor.
        disparity_right: ``(H, W)`` float disparity on the right grid, pixels; NaN = invalid.
        height, width: the target (left) sensor size; default the source's.

    Returns:
        :class:`SubpixelEvents` with ``x = x_r + D^r(y, x_r)`` in ``[0, W - 1]``; events outside
        or with invalid disparity are dropped. Feed them to
        :func:`evstereo.events.representations.voxel_grid_from_arrays` for bilinear splatting.

    Raises:
        ShapeError: ``disparity_right`` is not ``(H, W)``.

    Examples:
        >>> ev = Events(x=[0, 1], y=[0, 0], t=[0, 1], p=[1, -1], height=1, width=4)
        >>> warp_by_disparity_subpixel(ev, np.array([[0.25, 3.0, 0.0, 0.0]])).x.tolist()
        [0.25]
    """
    H, W = _target_size(events, height, width)
    x_left = events.x + _lookup(events, disparity_right)  # (E,) float64
    with np.errstate(invalid="ignore"):
        keep = (x_left >= 0) & (x_left <= W - 1)
    if H < events.height:
        keep &= events.y < H
    return SubpixelEvents(
        x=x_left[keep],
        y=events.y[keep],
        t=events.t[keep],
        p=events.p[keep],
        index=np.flatnonzero(keep),
        height=H,
        width=W,
    )
