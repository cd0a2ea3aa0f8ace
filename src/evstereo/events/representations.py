"""Dense representations of an event window: voxel grid, count image, event frame.

The voxel grid follows the E2VID convention (``DESIGN.md``, ``FACTS.md``): with ``B`` bins and the
window ``[t0, t1]``, each event's time is normalised to ``t* = (B - 1)(t - t0) / (t1 - t0)`` in
``[0, B - 1]``; the event adds ``p (1 - δ)`` to bin ``⌊t*⌋`` and ``p δ`` to bin ``⌊t*⌋ + 1``, with
``δ = t* - ⌊t*⌋`` and ``p`` in {-1, +1}. Optionally the non-zero cells are then normalised to
mean 0 and (population) standard deviation 1.

Precision: times are normalised and weights accumulated in float64; the grid is returned as
float32. The numpy path uses ``np.bincount`` on flat pixel indices and exploits the time order of
the events (each time bin is a contiguous slice of the stream), so it never loops over events in
Python. The torch path (:func:`to_voxel_grid_torch`) uses ``index_add_`` and works on any device.

Glossary: ``E`` events, ``B`` time bins, ``N`` batch, ``H``, ``W`` sensor rows and columns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from evstereo.errors import ConfigError, EmptyWindowError, EventsError, ShapeError
from evstereo.events.container import Events

if TYPE_CHECKING:  # pragma: no cover
    import torch

_CHUNK = 1 << 19
"""Events per chunk of the numpy voxel grid (temporaries of 4 MiB)."""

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
    The input buffer is overwritten (it is internal).
    """
    keep = np.abs(grid) > _ZERO_TOL
    grid *= keep
    if not normalize:
        return grid.astype(np.float32)
    flat = grid.reshape(-1)
    count = np.count_nonzero(keep)
    if count == 0:
        return grid.astype(np.float32)
    mean = float(flat.sum()) / count
    # einsum, not np.dot: BLAS threads stall on a busy machine
    var = max(float(np.einsum("i,i->", flat, flat)) / count - mean * mean, 0.0)
    std = var**0.5
    scale = 1.0 / std if std > 1e-12 * max(abs(mean), 1.0) else 1.0
    grid -= mean
    grid *= scale
    grid *= keep
    return grid.astype(np.float32)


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

    The events of one time bin are a contiguous slice of the stream; each slice is processed in
    chunks of :data:`_CHUNK` events so that the temporaries stay in the CPU cache.
    """
    num_pixels = height * width
    grid = np.zeros((num_bins, num_pixels), dtype=np.float64)
    n = len(t)
    if num_bins == 1 or span_us == 0:
        for start in range(0, n, _CHUNK):
            stop = min(start + _CHUNK, n)
            pix = np.multiply(y[start:stop], width, dtype=np.intp)  # (E_c,) flat pixel index
            pix += x[start:stop]
            grid[0] += np.bincount(pix, weights=weight[start:stop], minlength=num_pixels)
        return grid
    gaps = num_bins - 1
    # Slice k holds the events with k <= t* < k + 1 (the last one also t* = B - 1); its first
    # event is the first with (t - t0) (B - 1) >= k span, found exactly in integers.
    firsts = [t0 - (-k * span_us // gaps) for k in range(1, gaps)]
    edges = [0, *np.searchsorted(t, firsts, side="left").tolist(), n]
    per_bin = gaps / span_us
    for k in range(gaps):
        for start in range(edges[k], edges[k + 1], _CHUNK):
            stop = min(start + _CHUNK, edges[k + 1])
            pix = np.multiply(y[start:stop], width, dtype=np.intp)  # (E_c,) flat pixel index
            pix += x[start:stop]
            w = weight[start:stop]
            delta = np.subtract(t[start:stop], t0)  # (E_c,) int64, exact
            delta = delta * per_bin  # t*, float64
            delta -= k  # δ in [0, 1]
            delta *= w  # p δ, the share of bin k + 1
            upper = np.bincount(pix, weights=delta, minlength=num_pixels)
            grid[k] += np.bincount(pix, weights=w, minlength=num_pixels)
            grid[k] -= upper
            grid[k + 1] += upper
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


# --- torch -------------------------------------------------------------------------------


def _normalise_nonzero_torch(grid: torch.Tensor) -> torch.Tensor:
    """Per-sample :func:`_finish` on ``(N, B, H, W)`` float64 (residues already zeroed)."""
    N = grid.shape[0]
    flat = grid.reshape(N, -1)
    keep = (flat != 0).to(flat.dtype)
    count = keep.sum(dim=1).clamp(min=1.0)  # (N,)
    mean = flat.sum(dim=1) / count
    var = ((flat * flat).sum(dim=1) / count - mean * mean).clamp(min=0.0)
    std = var.sqrt()
    flat_std = std <= 1e-12 * mean.abs().clamp(min=1.0)
    scale = 1.0 / std.masked_fill(flat_std, 1.0)
    out = (flat - mean[:, None]) * scale[:, None] * keep
    return out.reshape(grid.shape)


def _accumulate_torch(
    grid: torch.Tensor,
    first_cell: torch.Tensor,
    y: torch.Tensor,
    x: torch.Tensor,
    rel: torch.Tensor,
    span: int | torch.Tensor,
    p: torch.Tensor,
    num_bins: int,
    height: int,
    width: int,
) -> None:
    """Add the time-bilinear weights of the events to the flat float64 ``grid`` in place.

    ``first_cell`` is ``(E,)`` int64, the flat index of bin 0 of each event's sample (zeros for
    one sample); ``rel = t - t0`` int64 in ``[0, span]``; ``span`` an int or ``(E,)`` int64.
    The bin and the remainder are found exactly in integers: ``⌊t*⌋ = rel (B-1) // span``,
    ``δ = (rel (B-1) - ⌊t*⌋ span) / span``.
    """
    import torch

    hw = height * width
    pix = y * width + x  # (E,) int64 flat pixel
    weight = (p > 0).to(torch.float64).mul_(2.0).sub_(1.0)  # ±1; {0, 1} polarity works too
    if num_bins == 1:
        grid.index_add_(0, pix.add_(first_cell), weight)
        return
    if isinstance(span, int):
        safe_span: int | torch.Tensor = max(span, 1)
        span_f: float | torch.Tensor = float(safe_span)
    else:
        safe_span = span.clamp(min=1)
        span_f = safe_span.to(torch.float64)
    scaled = rel * (num_bins - 1)
    lower = torch.div(scaled, safe_span, rounding_mode="floor").clamp_(max=num_bins - 2)
    delta = scaled.sub_(lower * safe_span).to(torch.float64).div_(span_f)  # δ in [0, 1]
    upper = delta.mul_(weight)  # p δ, the share of bin ⌊t*⌋ + 1
    base = lower.mul_(hw).add_(pix).add_(first_cell)  # (E,) flat cell of bin ⌊t*⌋
    grid.index_add_(0, base, weight.sub_(upper))
    grid.index_add_(0, base.add_(hw), upper)


def _check_torch_inputs(tensors: list[torch.Tensor]) -> int:
    n = tensors[2].shape[0] if tensors[2].ndim == 1 else -1
    if any(v.ndim != 1 or v.shape[0] != n for v in tensors):
        raise ShapeError(
            "x, y, t, p (and batch_index) must be 1-D of one length, got shapes "
            f"{[tuple(v.shape) for v in tensors]}"
        )
    return n


def _check_coordinates(x: torch.Tensor, y: torch.Tensor, height: int, width: int) -> None:
    if x.min() < 0 or x.max() >= width or y.min() < 0 or y.max() >= height:
        raise EventsError(
            f"event coordinates must lie inside the {height}x{width} sensor, got x in "
            f"[{int(x.min())}, {int(x.max())}], y in [{int(y.min())}, {int(y.max())}]"
        )


def _finish_torch(grid: torch.Tensor, normalize: bool, dtype: torch.dtype | None) -> torch.Tensor:
    import torch

    grid = grid.masked_fill_(grid.abs() <= _ZERO_TOL, 0.0)
    if normalize:
        grid = _normalise_nonzero_torch(grid)
    return grid.to(torch.float32 if dtype is None else dtype)


def to_voxel_grid_torch(
    x: torch.Tensor,
    y: torch.Tensor,
    t: torch.Tensor,
    p: torch.Tensor,
    num_bins: int,
    height: int,
    width: int,
    *,
    normalize: bool = True,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    allow_empty: bool = False,
    dtype: torch.dtype | None = None,
) -> torch.Tensor:
    """:func:`to_voxel_grid` on torch tensors, on their device (same values as numpy).

    Args:
        x, y: ``(E,)`` integer columns and rows; t: ``(E,)`` int64 microseconds (need not be
            sorted: the window defaults to the earliest and latest event); p: ``(E,)`` polarity,
            positive = ON, zero or negative = OFF ({-1, +1} or {0, 1}). Other arguments as in
            :func:`to_voxel_grid`.
        dtype: output dtype (default float32); weights are accumulated in float64.

    Returns:
        ``(B, H, W)`` tensor of ``dtype`` on the events' device.

    Raises:
        ConfigError: ``num_bins < 1``.
        ShapeError: inputs not 1-D of one length.
        EmptyWindowError: no events and ``allow_empty`` is false.
        EventsError: coordinates outside the sensor, events outside the given window.

    Examples:
        >>> import torch
        >>> v = to_voxel_grid_torch(torch.tensor([0, 1]), torch.tensor([0, 0]),
        ...     torch.tensor([0, 10]), torch.tensor([1, -1]), 2, 1, 2, normalize=False)
        >>> v[:, 0].tolist()
        [[1.0, 0.0], [0.0, -1.0]]
    """
    import torch

    num_bins = _check_num_bins(num_bins)
    n = _check_torch_inputs([x, y, t, p])
    B, H, W = num_bins, int(height), int(width)
    grid = torch.zeros(B * H * W, dtype=torch.float64, device=t.device)
    if n == 0:
        if t_start_us is not None and t_end_us is not None and int(t_end_us) <= int(t_start_us):
            raise EventsError(
                f"voxel window end {t_end_us} us must be after its start {t_start_us} us"
            )
        if not allow_empty:
            raise EmptyWindowError("a voxel grid of no events; pass allow_empty=True to get zeros")
        return _finish_torch(grid.reshape(B, H, W)[None], False, dtype)[0]
    x, y, t = x.long(), y.long(), t.long()
    _check_coordinates(x, y, H, W)
    t0, t1 = _time_window(int(t.min()), int(t.max()), t_start_us, t_end_us)
    zero = torch.zeros((), dtype=torch.long, device=t.device)
    _accumulate_torch(grid, zero, y, x, t - t0, t1 - t0, p, B, H, W)
    return _finish_torch(grid.reshape(1, B, H, W), normalize, dtype)[0]


def to_voxel_grid_torch_batched(
    x: torch.Tensor,
    y: torch.Tensor,
    t: torch.Tensor,
    p: torch.Tensor,
    batch_index: torch.Tensor,
    batch_size: int,
    num_bins: int,
    height: int,
    width: int,
    *,
    normalize: bool = True,
    t_start_us: torch.Tensor | None = None,
    t_end_us: torch.Tensor | None = None,
    dtype: torch.dtype | None = None,
) -> torch.Tensor:
    """Voxel grids of several event windows at once, on the events' device.

    Args:
        x, y: ``(E,)`` integer columns and rows.
        t: ``(E,)`` int64 microseconds (need not be sorted).
        p: ``(E,)`` polarity, positive = ON, zero or negative = OFF.
        batch_index: ``(E,)`` int64 sample of each event in ``[0, N)``.
        batch_size: ``N``.
        num_bins, height, width: ``B``, ``H``, ``W``.
        normalize: per-sample normalisation of the non-zero cells (as :func:`to_voxel_grid`).
        t_start_us, t_end_us: ``(N,)`` int64 windows; by default each sample's earliest and
            latest event. A sample without events gives zeros.
        dtype: output dtype (default float32); accumulation is float64.

    Returns:
        ``(N, B, H, W)`` tensor.

    Raises:
        ConfigError: ``num_bins < 1``.
        ShapeError: inputs of different lengths or not 1-D.
        EventsError: coordinates outside the sensor or events outside their window.
    """
    import torch

    num_bins = _check_num_bins(num_bins)
    n = _check_torch_inputs([x, y, t, p, batch_index])
    device = t.device
    N, B, H, W = int(batch_size), num_bins, int(height), int(width)
    grid = torch.zeros(N * B * H * W, dtype=torch.float64, device=device)
    if n == 0:
        return _finish_torch(grid.reshape(N, B, H, W), False, dtype)
    x, y, t, sample = x.long(), y.long(), t.long(), batch_index.long()
    _check_coordinates(x, y, H, W)
    if sample.min() < 0 or sample.max() >= N:
        raise EventsError(
            f"batch_index must lie in [0, {N}), got [{int(sample.min())}, {int(sample.max())}]"
        )
    big = torch.iinfo(torch.long).max
    if t_start_us is None:
        first = torch.full((N,), big, dtype=torch.long, device=device)
        first = first.scatter_reduce(0, sample, t, reduce="amin")
    else:
        first = torch.as_tensor(t_start_us, dtype=torch.long, device=device).reshape(N)
    if t_end_us is None:
        last = torch.full((N,), -big, dtype=torch.long, device=device)
        last = last.scatter_reduce(0, sample, t, reduce="amax")
    else:
        last = torch.as_tensor(t_end_us, dtype=torch.long, device=device).reshape(N)
    rel = t - first[sample]  # (E,) int64
    span = (last - first)[sample]  # (E,) int64
    if (rel < 0).any() or (rel > span).any():
        raise EventsError("events lie outside their voxel window [t_start_us, t_end_us]")
    _accumulate_torch(grid, sample * (B * H * W), y, x, rel, span, p, B, H, W)
    return _finish_torch(grid.reshape(N, B, H, W), normalize, dtype)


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
