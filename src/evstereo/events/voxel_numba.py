"""Compiled (numba) accumulation of the E2VID voxel grid of integer event coordinates.

One pass over the events: each adds ``p (1 - δ)`` to its time bin ``k = ⌊t*⌋`` and ``p δ`` to
bin ``k + 1`` (:mod:`evstereo.events.representations` has the convention), in float64. The bin
of an event is found in integers, ``k = min(⌊(t - t0)(B - 1) / span⌋, B - 2)``, the same slices
as the numpy path's ``searchsorted`` on exact integer edges; ``δ = (t - t0)(B - 1) / span - k``
in float64. Only the order of the float64 additions differs from the numpy path, so the float32
grids agree to rounding. Compiled on first use and cached under ``__pycache__``.

Glossary: ``E`` events, ``B`` time bins, ``P`` pixels (``H * W``, row-major flat index).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, boundscheck=False)
def accumulate_voxel(
    x: np.ndarray,
    y: np.ndarray,
    weight: np.ndarray,
    t: np.ndarray,
    t0: int,
    span_us: int,
    width: int,
    grid: np.ndarray,
) -> None:
    """Add the events to ``grid`` ``(B, P)`` float64, in place.

    Args:
        x, y: ``(E,)`` integer columns in ``[0, W)`` and rows in ``[0, H)`` (not checked).
        weight: ``(E,)`` signed weight of each event (the polarity).
        t: ``(E,)`` int64 microseconds in ``[t0, t0 + span_us]``.
        span_us: ``t1 - t0``; 0 (or ``B == 1``) puts every event in bin 0.
    """
    num_bins = grid.shape[0]
    gaps = num_bins - 1
    n = t.shape[0]
    if gaps == 0 or span_us == 0:
        for i in range(n):
            grid[0, np.intp(y[i]) * width + np.intp(x[i])] += np.float64(weight[i])
        return
    per_bin = gaps / span_us
    for i in range(n):
        pix = np.intp(y[i]) * width + np.intp(x[i])
        offset = t[i] - t0
        t_star = offset * per_bin
        # k from the float t*, corrected to the exact integer floor (a division costs more)
        k = np.intp(t_star)
        scaled = offset * gaps
        if k * span_us > scaled:
            k -= 1
        elif (k + 1) * span_us <= scaled:
            k += 1
        if k >= gaps:
            k = gaps - 1
        w = np.float64(weight[i])
        upper = (t_star - k) * w
        grid[k, pix] += w - upper
        grid[k + 1, pix] += upper


@numba.njit(cache=True, nogil=True, boundscheck=False)
def finish_voxel(grid: np.ndarray, zero_tol: float, normalize: bool) -> np.ndarray:
    """The float32 grid of a float64 one (any shape): cells with ``|v| <= zero_tol`` become 0;
    with ``normalize`` the others are shifted and scaled to mean 0, population std 1 (only
    shifted when they all have one value). ``grid`` is not modified."""
    flat = grid.reshape(-1)
    out = np.zeros(flat.shape[0], np.float32)
    count = 0
    total = 0.0
    squares = 0.0
    for i in range(flat.shape[0]):
        v = flat[i]
        if abs(v) > zero_tol:
            count += 1
            total += v
            squares += v * v
    mean, scale = 0.0, 1.0
    if normalize and count > 0:
        mean = total / count
        var = max(squares / count - mean * mean, 0.0)
        std = var**0.5
        if std > 1e-12 * max(abs(mean), 1.0):
            scale = 1.0 / std
    for i in range(flat.shape[0]):
        v = flat[i]
        if abs(v) > zero_tol:
            out[i] = np.float32((v - mean) * scale)
    return out.reshape(grid.shape)
