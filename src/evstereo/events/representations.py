"""Dense representations of an event window: voxel grid, count image, event frame.

The voxel grid follows the E2VID convention (``docs/conventions.md``): with ``B`` bins and the
window ``[t0, t1]``, each event's time is normalised to ``t* = (B - 1)(t - t0) / (t1 - t0)`` in
``[0, B - 1]``; the event adds ``p (1 - δ)`` to bin ``⌊t*⌋`` and ``p δ`` to bin ``⌊t*⌋ + 1``, with
``δ = t* - ⌊t*⌋`` and ``p`` in {-1, +1}. Optionally the non-zero cells are then normalised to
mean 0 and (population) standard deviation 1.

Precision: times are normalised and weights accumulated in float64; the grid is returned as
float32. The CPU path is one compiled (numba) pass over the events
(:mod:`evstereo.events.voxel_numba`). The torch path (:mod:`evstereo.events.voxel_torch`) gives the same grid on any device.

Glossary: ``E`` events, ``B`` time bins, ``N`` batch, ``H``, ``W`` sensor rows and columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evstereo.errors import ConfigError, EmptyWindowError, EventsError
from evstereo.events.container import Events

_ZERO_TOL = 1e-9
"""Cells with ``|value| <= _ZERO_TOL`` (exact ON/OFF cancellations up to float64 rounding) are
set to 0, so that "non-zero" does not depend on the order of summation."""


def _check_num_bins(num_bins: int) -> int:
    if isinstance(num_bins, bool) or not isinstance(num_bins, (int, np.integer)) or num_bins < 1:
        raise ConfigError(f"num_bins must be an integer >= 1, got {num_bins!r}")
    return int(num_bins)


def _time_window(
    t_first: int, t_last: int, t_start_us: int | None, t_end_us: int | None
) -> tuple[int, int]:
    """``(t0, t1)`` of the normalisation, checking that the events lie inside."""
    t0 = t_first if t_start_us is None else int(t_start_us)
    t1 = t_last if t_end_us is None else int(t_end_us)
    if t_start_us is not None and t_end_us is not None and t1 <= t0:
        raise EventsError(f"voxel window end {t1} us must be after its start {t0} us")
    if t_first < t0 or t_last > t1:
        raise EventsError(
            f"events span [{t_first}, {t_last}] us, outside the voxel window [{t0}, {t1}] us; "
            "select them first with events.window(t_start_us, t_end_us)"
        )
    return t0, t1


def _finish(grid: np.ndarray, normalize: bool) -> np.ndarray:
    """Float64 grid to float32: residues ``|v| <= _ZERO_TOL`` set to 0, then the optional
    normalisation of the non-zero cells to mean 0, population std 1 (zeros stay zero).

    When the non-zero cells all have one value (std 0) they are only shifted by the mean.
    Compiled (:func:`evstereo.events.voxel_numba.finish_voxel`): one pass for the sums, one
    for the output.
    """
    from evstereo.events.voxel_numba import finish_voxel

    return finish_voxel(np.ascontiguousarray(grid, np.float64), _ZERO_TOL, bool(normalize))


def _accumulate_time_bilinear(
    x: np.ndarray,
    y: np.ndarray,
    weight: np.ndarray,
    t: np.ndarray,
    t0: int,
    span_us: int,
    num_bins: int,
    height: int,
    width: int,
) -> np.ndarray:
    """Sum ``weight`` split between two time bins per event: ``(B, H * W)`` float64.

    Args:
        x, y: ``(E,)`` integer columns in ``[0, W)`` and rows in ``[0, H)``.
        weight: ``(E,)`` signed weight of each event (polarity, possibly times a spatial weight).
        t: ``(E,)`` int64 microseconds, non-decreasing, in ``[t0, t0 + span_us]``.
        span_us: ``t1 - t0``; 0 puts every event in bin 0.

    One compiled pass over the events (:func:`evstereo.events.voxel_numba.accumulate_voxel`).
    """
    from evstereo.events.voxel_numba import accumulate_voxel

    grid = np.zeros((num_bins, height * width), dtype=np.float64)
    accumulate_voxel(x, y, weight, t, int(t0), int(span_us), int(width), grid)
    return grid


def voxel_grid_from_arrays(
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
    """Voxel grid of events given as arrays; ``x`` may be real-valued (bilinear splatting in x).

    Args:
        x: ``(E,)`` columns. Integers, or floats in ``[0, W - 1]`` (for instance from
            :func:`evstereo.events.warp.warp_by_disparity_subpixel`): a float column is split
            between ``⌊x⌋`` and ``⌊x⌋ + 1`` with weights ``1 - f`` and ``f``.
        y: ``(E,)`` integer rows in ``[0, H)``.
        t: ``(E,)`` integer microseconds, non-decreasing.
        p: ``(E,)`` polarity: positive = ON, zero or negative = OFF (so {-1, +1} and {0, 1}
            both work).
        num_bins, height, width, normalize, t_start_us, t_end_us, allow_empty: as in
            :func:`to_voxel_grid`.

    Returns:
        ``(B, H, W)`` float32.

    Raises:
        ConfigError: ``num_bins < 1``.
        EventsError: lengths differ, times unsorted, coordinates outside the sensor, events
            outside the given window.
        EmptyWindowError: no events and ``allow_empty`` is false.
    """
    num_bins = _check_num_bins(num_bins)
    x, y, t, p = (np.asarray(a) for a in (x, y, t, p))
    n = len(t)
    if not (x.shape == y.shape == t.shape == p.shape == (n,)):
        raise EventsError(
            f"x, y, t, p must be 1-D of one length, got shapes {x.shape}, {y.shape}, "
            f"{t.shape}, {p.shape}"
        )
    if n == 0:
        if not allow_empty:
            raise EmptyWindowError("a voxel grid of no events; pass allow_empty=True to get zeros")
        return np.zeros((num_bins, height, width), dtype=np.float32)
    t = t.astype(np.int64, copy=False)
    if np.any(t[1:] < t[:-1]):
        raise EventsError("event times must be sorted (non-decreasing) for a voxel grid")
    if y.min() < 0 or y.max() >= height:
        raise EventsError(f"y must lie in [0, {height}), got [{y.min()}, {y.max()}]")
    if x.dtype.kind == "f":
        if not np.all(np.isfinite(x)) or x.min() < 0 or x.max() > width - 1:
            raise EventsError(f"real-valued x must lie in [0, {width - 1}]")
    elif x.min() < 0 or x.max() >= width:
        raise EventsError(f"x must lie in [0, {width}), got [{x.min()}, {x.max()}]")
    t0, t1 = _time_window(int(t[0]), int(t[-1]), t_start_us, t_end_us)
    span = t1 - t0
    signed = np.where(p > 0, 1, -1).astype(np.int8)  # (E,) ±1
    if x.dtype.kind == "f":
        x0 = np.floor(x)
        frac = x - x0
        left = x0.astype(np.intp)
        # The right neighbour of column W - 1 gets weight 0; keep its index inside the row.
        right = np.minimum(left + 1, width - 1)
        weight = signed.astype(np.float64)
        grid = _accumulate_time_bilinear(
            left, y, weight * (1.0 - frac), t, t0, span, num_bins, height, width
        )
        grid += _accumulate_time_bilinear(
            right, y, weight * frac, t, t0, span, num_bins, height, width
        )
    else:
        grid = _accumulate_time_bilinear(x, y, signed, t, t0, span, num_bins, height, width)
    return _finish(grid.reshape(num_bins, height, width), normalize)


def to_voxel_grid(
    events: Events,
    num_bins: int,
    normalize: bool = True,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    *,
    allow_empty: bool = False,
) -> np.ndarray:
    """E2VID voxel grid of an event window.

    Args:
        events: the window's events (``E`` events on an ``H`` x ``W`` sensor).
        num_bins: ``B >= 1`` time bins.
        normalize: normalise the non-zero cells to mean 0, population std 1 (zeros stay 0; when
            all non-zero cells are equal they are only shifted).
        t_start_us, t_end_us: the normalisation window ``[t0, t1]``; by default the times of the
            first and the last event. Every event must lie inside it. When the events share one
            time (``t1 == t0``) they all fall in bin 0.
        allow_empty: return zeros for a window without events instead of raising.

    Returns:
        ``(B, H, W)`` float32.

    Raises:
        ConfigError: ``num_bins < 1``.
        EmptyWindowError: no events and ``allow_empty`` is false.
        EventsError: events outside the given window, or an end not after the start.

    Examples:
        >>> ev = Events(x=[0, 1, 1], y=[0, 0, 0], t=[0, 5, 10], p=[1, 1, -1], height=1, width=2)
        >>> to_voxel_grid(ev, 3, normalize=False)[:, 0].tolist()
        [[1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
    """
    num_bins = _check_num_bins(num_bins)
    if not isinstance(events, Events):
        raise EventsError(f"to_voxel_grid takes an Events, got {type(events).__name__}")
    H, W = events.height, events.width
    if len(events) == 0:
        if t_start_us is not None and t_end_us is not None and int(t_end_us) <= int(t_start_us):
            raise EventsError(
                f"voxel window end {t_end_us} us must be after its start {t_start_us} us"
            )
        if not allow_empty:
            raise EmptyWindowError(
                "a voxel grid of an empty event window; pass allow_empty=True to get zeros"
            )
        return np.zeros((num_bins, H, W), dtype=np.float32)
    t = events.t
    t0, t1 = _time_window(int(t[0]), int(t[-1]), t_start_us, t_end_us)
    grid = _accumulate_time_bilinear(events.x, events.y, events.p, t, t0, t1 - t0, num_bins, H, W)
    return _finish(grid.reshape(num_bins, H, W), normalize)


def voxel_windows(
    events: Events,
    t_end_us: int,
    window_us: int,
    count: int,
    num_bins: int,
    *,
    normalize: bool = True,
) -> np.ndarray:
    """Voxel grids of ``count`` consecutive windows of ``window_us`` ending at ``t_end_us``.

    Window ``k`` (oldest first) is ``[t_end - (count - k) window, t_end - (count - k - 1)
    window)``, its grid :func:`to_voxel_grid` over exactly that span; an empty window (before
    the stream's start, say) gives zeros. The recurrent reconstructors' history
    (``data.recon_history``) is built this way.

    Returns:
        ``(count, B, H, W)`` float32.
    """
    starts = [int(t_end_us) - j * int(window_us) for j in range(int(count), 0, -1)]
    grids = [
        to_voxel_grid(
            events.window(a, a + int(window_us)),
            num_bins,
            normalize,
            t_start_us=a,
            t_end_us=a + int(window_us),
            allow_empty=True,
        )
        for a in starts
    ]
    return np.ascontiguousarray(np.stack(grids), np.float32)


def to_count_image(events: Events) -> np.ndarray:
    """Per-pixel event counts by polarity.

    Args:
        events: ``E`` events on an ``H`` x ``W`` sensor (may be empty).

    Returns:
        ``(2, H, W)`` float32: channel 0 counts ON (+1) events, channel 1 OFF (-1) events.

    Examples:
        >>> ev = Events(x=[0, 0, 1], y=[0, 0, 0], t=[0, 1, 2], p=[1, 1, -1], height=1, width=2)
        >>> to_count_image(ev)[:, 0].tolist()
        [[2.0, 0.0], [0.0, 1.0]]
    """
    H, W = events.height, events.width
    index = np.multiply(events.y, W, dtype=np.intp)
    index += events.x
    index[events.p < 0] += H * W
    counts = np.bincount(index, minlength=2 * H * W)
    return counts.reshape(2, H, W).astype(np.float32)


def to_event_frame(events: Events) -> np.ndarray:
    """Signed sum of polarities per pixel.

    Returns:
        ``(H, W)`` float32, ``sum of p`` over the events at each pixel.

    Examples:
        >>> ev = Events(x=[0, 0, 1], y=[0, 0, 0], t=[0, 1, 2], p=[1, 1, -1], height=1, width=2)
        >>> to_event_frame(ev).tolist()
        [[2.0, -1.0]]
    """
    H, W = events.height, events.width
    index = np.multiply(events.y, W, dtype=np.intp)
    index += events.x
    frame = np.bincount(index, weights=events.p, minlength=H * W)
    return frame.reshape(H, W).astype(np.float32)


# --- transforms ----------------------------------------------------------------------------


@dataclass(frozen=True)
class VoxelGrid:
    """Transform: ``VoxelGrid(num_bins, normalize)(events)`` is :func:`to_voxel_grid`.

    Examples:
        >>> ev = Events(x=[0, 1], y=[0, 0], t=[0, 10], p=[1, -1], height=1, width=2)
        >>> VoxelGrid(num_bins=2)(ev).shape
        (2, 1, 2)
    """

    num_bins: int
    normalize: bool = True
    allow_empty: bool = False

    def __post_init__(self) -> None:
        _check_num_bins(self.num_bins)

    def __call__(self, events: Events) -> np.ndarray:
        return to_voxel_grid(events, self.num_bins, self.normalize, allow_empty=self.allow_empty)


@dataclass(frozen=True)
class CountImage:
    """Transform: :func:`to_count_image`, ``(2, H, W)`` float32."""

    def __call__(self, events: Events) -> np.ndarray:
        return to_count_image(events)


@dataclass(frozen=True)
class EventFrame:
    """Transform: :func:`to_event_frame`, ``(H, W)`` float32."""

    def __call__(self, events: Events) -> np.ndarray:
        return to_event_frame(events)
