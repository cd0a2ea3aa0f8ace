"""The voxel grid in torch: one window (:func:`to_voxel_grid_torch`) or a batch of windows
(:func:`to_voxel_grid_torch_batched`), on any device.

The same definition as :func:`evstereo.events.to_voxel_grid` (``representations``: E2VID's
bilinear time bins, optional normalisation of the non-zero cells), accumulated in float64 with
``index_add_``, so the two paths agree to float32 rounding (``tests/events`` checks it).

Glossary: ``E`` events, ``B`` time bins, ``N`` batch, ``H``, ``W`` sensor rows and columns.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from evstereo.errors import EmptyWindowError, EventsError, ShapeError
from evstereo.events.representations import _ZERO_TOL, _check_num_bins, _time_window

if TYPE_CHECKING:  # pragma: no cover
    import torch  # imported inside the functions: `import evstereo.events` stays torch-free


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
