"""Compiled (numba) kernels of :class:`evstereo.sim.EventSimulator`'s ``"numba"`` backend.

One frame interval is one pass over the pixels by chunks (:func:`frame_events`: a vectorised
loop computing each pixel's differences to its reference and whether it crosses, then the
emission of the crossing pixels' events into preallocated buffers), then one counting sort of
the interval's events by time offset straight into the output. :func:`run_frames` drives both
over a run of frames in one call (per-frame Python calls cost a noticeable share of the time),
and stops with a status whenever a buffer is too small, to be called again once the caller
grew it; :func:`run_block` and :func:`sort_frames` are the same work split between threads
(:mod:`evstereo.sim.threaded`). The arithmetic is the numpy reference path's, operation for
operation in float32 (fastmath off, so no reassociation and no fused multiply-adds), so the two
backends give the same bytes. The log response is computed by numpy outside the kernel and
passed in (numpy's vectorised ``log`` and the C library's ``logf`` may differ in the last bit;
numpy's is also faster). Over all pixels rather than only those that may cross (the numpy
path's trick for the ``clean`` settings): per candidate, the intensity bounds cost two scalar
``exp`` calls, more than numpy's log of the whole frame. The two paths give the same events.

The kernels modify the state arrays they are given (they are internal, not pure functions).
Compiled on first use and cached under ``__pycache__`` (``cache=True``).

Glossary: ``P`` pixels (``H * W``, row-major flat index), ``E`` events.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

_TINY = np.float32(1e-12)

DONE, NEED_SCRATCH, NEED_OUT, BAD_VALUES = 0, 1, 2, 3
"""Statuses of :func:`run_frames`: finished; grow the scratch event buffers; grow the output;
a frame holds values outside [0, 1] or NaN (its state already moved: the stream is spoilt)."""


CHUNK = 256
"""Pixels per vectorised pass of :func:`frame_events` (a multiple of 64: one bit mask per 64)."""

_GATHER_LSB = np.uint64(0x0102040810204080)  # (w * this) >> 56: bit j = low bit of byte j


@numba.njit(cache=True, nogil=True)
def frame_events(
    x, log_x, log_knee, log_state, ref, c_on, c_off, leak_slope, knee, log_slope, filter_on,
    gain255, gain20, leak_on, leak_old, leak_new, rebase, last_us, refractory_us, xy_table,
    t0, dt_us, d0s, d1s, crossing, s_xy, s_off, s_pol, phase, j, m, n, noise_xy, noise_off,
    noise_pol,
):  # fmt: skip
    """The unsorted events of one frame interval over a run of pixels (the whole frame, or a
    block), then the interval's shot noise, appended to ``s_*`` at ``n``; resumable where it
    stopped.

    The pixels go by chunks of :data:`CHUNK`. Per chunk, a branch-free loop that the compiler
    vectorises computes the new (filtered) log intensity, its differences to the reference at
    the interval's start and end, and a crossing flag per pixel. The flags are then read 8 at a
    time and gathered into one bit mask per 64 pixels, whose set bits are visited in order: one
    hard-to-predict branch per 64 pixels rather than one per pixel. Event ``k``
    (``k = 1..floor(d1 / C)``, ``C`` the signed threshold) of a crossing pixel is at
    ``rint((k C - d0) / (d1 - d0) dt_us)`` µs after ``t0``, clipped to ``[0, dt_us]``; with
    ``refractory_us > 0`` an event closer than that to the pixel's last emitted one is dropped.
    Events go in pixel order, then crossing order. Everything is in this one function: a call
    of a compiled function per chunk or per pixel costs more than the work (the arrays'
    reference counts), and so do slices.

    Args:
        x: ``(K,)`` float32 linear intensity of the run of pixels (every per-pixel array here
            is a view of the same ``K`` pixels).
        log_x: ``(K,)`` float32 ``ln(x)`` computed by numpy (``-inf`` at 0 is fine).
        log_knee: float32 ``ln(knee)`` computed by numpy; used below the knee, so that
            ``ln(max(x, knee))`` is the numpy path's value.
        log_state: ``(K,)`` float32 previous (filtered) log; overwritten with the new one.
        ref: ``(K,)`` float32 references; the leak drift is folded in when ``rebase``.
        c_on, c_off: ``(K,)`` float32 thresholds (positive).
        leak_slope: ``(K,)`` float32 drift of the reference, log units per second.
        knee, log_slope: the response's knee and slope below it (float32).
        filter_on, gain255, gain20: low-pass filter, ``eps = min(1, gain255 x + gain20)``.
        leak_on, leak_old, leak_new, rebase: leak drift, ``leak_slope * leak_old`` /
            ``leak_new`` at the interval's ends (float32 seconds since the last rebase).
        last_us: ``(K,)`` int64 µs of each pixel's last emitted event (updated when
            ``refractory_us > 0``).
        xy_table: ``(K,)`` uint32 ``x | y << 16`` of each pixel.
        t0, dt_us: the interval's start and length (int64 µs).
        d0s, d1s, crossing: chunk buffers of :data:`CHUNK` (float32, float32, uint8), kept
            between a stop and its resume.
        s_xy, s_off, s_pol: the unsorted events (``x | y << 16`` uint32, offset uint32 µs,
            polarity int8 ±1).
        phase, j, m: where to resume: 0 starts the interval; 1 resumes in the chunk at pixel
            ``j`` (its pass done) at its pixel ``m``; 2 has only the noise left.
        n: events in ``s_*``.
        noise_xy, noise_off, noise_pol: the interval's shot noise (may be empty).

    Returns:
        ``(status, phase, j, m, n)``: :data:`DONE` (the interval is in), :data:`NEED_SCRATCH`
        with the resume point (nothing of the pixel that did not fit is written), or
        :data:`BAD_VALUES` (a value outside [0, 1] or NaN; the state of some pixels moved
        already: the stream is spoilt).
    """
    one = np.float32(1.0)
    zero = np.float32(0.0)
    dt_f = np.float32(dt_us)
    cap = s_xy.size
    words = crossing.view(np.uint64)
    n_px = x.size
    fresh = phase == 0
    if phase == 0:
        j, m = 0, 0
    while phase != 2 and j < n_px:
        w = min(CHUNK, n_px - j)
        first = np.uint64(j)
        if fresh:
            # unsigned indices throughout: numba checks every signed index for a negative
            # (wrap-around) value, which costs a noticeable share of these short loops
            bad = np.uint8(0)
            for k in range(w):
                u = np.uint64(k)
                i = first + u
                xi = x[i]
                bad |= np.uint8(not ((xi >= zero) & (xi <= one)))
                lc = log_x[i] if xi >= knee else log_knee
                ln = lc + min(xi, knee) * log_slope
                l_old = log_state[i]
                if filter_on:
                    eps = xi * gain255
                    eps = eps + gain20
                    eps = min(eps, one)
                    ln = (ln - l_old) * eps + l_old
                log_state[i] = ln
                r = ref[i]
                diff = ln - r
                d0 = l_old - r
                if leak_on:
                    diff = diff + leak_slope[i] * leak_new
                    d0 = d0 + leak_slope[i] * leak_old
                    if rebase:
                        ref[i] = r - leak_slope[i] * leak_new
                d0s[u] = d0
                d1s[u] = diff
                crossing[u] = np.uint8(diff >= c_on[i]) | np.uint8(diff <= -c_off[i])
            if bad:
                return BAD_VALUES, 1, j, 0, n
            for k in range(w, CHUNK):
                crossing[k] = 0
            m = 0
        fresh = True
        for g in range(m // 64, CHUNK // 64):
            mask = np.uint64(0)
            for q in range(8):
                byte_bits = (words[g * 8 + q] * _GATHER_LSB) >> np.uint64(56)
                mask |= byte_bits << np.uint64(8 * q)
            skip = m - 64 * g
            if skip > 0:
                mask &= ~((np.uint64(1) << np.uint64(skip)) - np.uint64(1))
            while mask:
                u = np.uint64(64 * g) + trailing_zeros(mask)
                i = first + u
                d0 = d0s[u]
                d1 = d1s[u]
                up = d1 > zero
                # selects rather than branches: the sign is unpredictable
                con = c_on[i]
                neg_coff = -c_off[i]
                step = con if up else neg_coff
                count_f = np.floor(d1 / step)
                count = np.int64(count_f)
                if n + count > cap:
                    return NEED_SCRATCH, 1, j, np.int64(u), n
                ref[i] = ref[i] + count_f * step
                denom = d1 - d0
                denom_on = max(denom, _TINY)
                denom_off = min(denom, -_TINY)
                denom = denom_on if up else denom_off
                pol = np.int8(up) * np.int8(2) - np.int8(1)
                per_unit = dt_f / denom
                xy = xy_table[i]
                last = last_us[i]
                for k in range(1, count + 1):
                    off = np.rint((np.float32(k) * step - d0) * per_unit)
                    if off < zero:
                        off = zero
                    elif off > dt_f:
                        off = dt_f
                    o = np.int64(off)
                    if refractory_us > 0:
                        if o + t0 - last < refractory_us:
                            continue
                        last = o + t0
                    at = np.uint64(n)
                    s_xy[at] = xy
                    s_off[at] = o
                    s_pol[at] = pol
                    n += 1
                if refractory_us > 0:
                    last_us[i] = last
                mask &= mask - np.uint64(1)
        j += CHUNK
    if n + noise_xy.size > cap:
        return NEED_SCRATCH, 2, j, m, n
    for k in range(noise_xy.size):
        s_xy[n] = noise_xy[k]
        s_off[n] = noise_off[k]
        s_pol[n] = noise_pol[k]
        n += 1
    return DONE, 0, 0, 0, n


@numba.njit(cache=True, nogil=True)
def sort_interval(
    xy, off, pol, lo, hi, dt_us, t0, counts, perm, out_x, out_y, out_t, out_p, base,
):  # fmt: skip
    """One interval's events, the segments ``[lo[s], hi[s])`` of ``xy``, ``off``, ``pol`` in
    segment order, stably sorted by ``off`` (uint32 µs in ``[0, dt_us]``) and written as
    ``x = xy & 0xFFFF``, ``y = xy >> 16`` (``xy`` uint32), ``t = t0 + off``, ``p = pol`` at
    ``out_*[base:base + n]`` (``n`` the events of all segments).

    A counting sort on the offset (its histogram, then one scattered write per event into the
    permutation ``perm``, uint32 of at least ``n``, then a gather); for a long interval with
    few events, where the histogram would cost more than the events, a stable merge sort.
    ``counts``: int64 scratch of at least ``dt_us + 2`` (a larger one is made when short).
    """
    n = 0
    for s in range(lo.size):
        n += hi[s] - lo[s]
    if dt_us < (1 << 16) or dt_us <= min(16 * n, 1 << 22):
        if counts.size < dt_us + 2:
            counts = np.empty(dt_us + 2, np.int64)
        for b in range(dt_us + 2):
            counts[b] = 0
        for s in range(lo.size):
            for e in range(lo[s], hi[s]):
                count_offset(counts, off[np.uint64(e)])
        for b in range(1, dt_us + 2):
            counts[b] += counts[b - 1]
        for s in range(lo.size):
            for e in range(lo[s], hi[s]):
                place(counts, perm, off[np.uint64(e)], e)
        gather_events(xy, off, pol, perm, n, t0, out_x, out_y, out_t, out_p, base)
    else:
        idx = np.empty(n, np.int64)
        k = 0
        for s in range(lo.size):
            for e in range(lo[s], hi[s]):
                idx[k] = e
                k += 1
        order = idx[np.argsort(off[idx], kind="mergesort")]
        gather_events(xy, off, pol, order, n, t0, out_x, out_y, out_t, out_p, base)


# Unsigned indices below: numba checks every signed index for a negative (wrap-around) value,
# which costs a noticeable share of these short loops.


@numba.njit(inline="always")
def count_offset(counts, o):
    """One event of offset ``o`` (uint32) into the histogram, shifted by one bin."""
    counts[o + np.uint32(1)] += 1


@numba.njit(inline="always")
def place(counts, perm, o, e):
    """Event ``e`` of offset ``o`` at its bin's next place in ``perm``."""
    at = np.uint64(counts[o])
    perm[at] = e
    counts[o] = np.int64(at) + 1


@numba.njit(cache=True, nogil=True)
def gather_events(xy, off, pol, order, n, t0, out_x, out_y, out_t, out_p, base):
    """Events ``order[:n]`` (unsigned or int64 indices) written as in :func:`sort_interval`."""
    out_x, out_y = out_x[base : base + n], out_y[base : base + n]
    out_t, out_p = out_t[base : base + n], out_p[base : base + n]
    for k in range(n):
        e = order[k]
        v = xy[e]
        out_x[k] = np.uint16(v & 0xFFFF)
        out_y[k] = np.uint16(v >> 16)
        out_t[k] = t0 + off[e]
        out_p[k] = pol[e]


@numba.njit(cache=True, nogil=True)
def run_frames(
    x, log_x, t_us, f, phase, j, m, n, base, filter_on, gain255, gain20, leak_on, leak_old,
    leak_new, rebase, log_knee, knee, log_slope, log_state, ref, c_on, c_off, leak_slope,
    last_us, refractory_us, xy_table, d0s, d1s, crossing, s_xy, s_off, s_pol, counts, perm,
    noise_start, noise_xy, noise_off, noise_pol, out_x, out_y, out_t, out_p,
):  # fmt: skip
    """The events of frames ``f..T`` (:func:`frame_events` over the whole frame, then the sort
    into ``out_*[base:]``), resumable where it stopped.

    Args:
        x, log_x: ``(T, P)`` float32 frames and their numpy ``ln``; frame ``f`` ends the
            interval ``(t_us[f], t_us[f + 1]]`` (``t_us``: ``(T + 1,)`` int64 µs).
        f, phase, j, m, n: where to resume: frame ``f`` at :func:`frame_events`'s ``phase``,
            ``j``, ``m`` with ``n`` events in ``s_*``, or at ``phase`` 3: its ``n`` events wait
            for the sort. ``(0, 0, 0, 0, 0)`` starts.
        base: events already in ``out_*``.
        gain255, gain20, leak_old, leak_new, rebase: ``(T,)`` per-interval filter gains and leak
            times (see :func:`frame_events`).
        noise_start: ``(T + 1,)`` int64; interval ``f``'s shot noise is ``noise_*[noise_start[f]:
            noise_start[f + 1]]`` (``x | y << 16`` uint32, offset uint32 µs, polarity int8).
        The rest: as in :func:`frame_events` and :func:`sort_interval` (``perm`` as long as
        ``s_xy``).

    Returns:
        ``(status, f, phase, j, m, n, base)``: a status of :data:`DONE` ... :data:`BAD_VALUES`
        and the resume point (``base``: events written so far).
    """
    n_frames = x.shape[0]
    lo, hi = np.zeros(1, np.int64), np.zeros(1, np.int64)  # one segment: the whole frame's
    while f < n_frames:
        t0 = t_us[f]
        dt_us = t_us[f + 1] - t0
        if phase < 3:
            if phase == 0:
                n = 0
            k0, k1 = noise_start[f], noise_start[f + 1]
            status, phase, j, m, n = frame_events(
                x[f], log_x[f], log_knee, log_state, ref, c_on, c_off, leak_slope, knee,
                log_slope, filter_on, gain255[f], gain20[f], leak_on, leak_old[f],
                leak_new[f], rebase[f], last_us, refractory_us, xy_table, t0, dt_us, d0s,
                d1s, crossing, s_xy, s_off, s_pol, phase, j, m, n, noise_xy[k0:k1],
                noise_off[k0:k1], noise_pol[k0:k1],
            )  # fmt: skip
            if status != DONE:
                return status, f, phase, j, m, n, base
            phase = 3
        if base + n > out_x.size:
            return NEED_OUT, f, phase, j, m, n, base
        hi[0] = n
        sort_interval(
            s_xy, s_off, s_pol, lo, hi, dt_us, t0, counts, perm, out_x, out_y, out_t, out_p, base
        )
        base += n
        f, phase = f + 1, 0
    return DONE, f, phase, j, m, n, base


# --- pixel blocks on several threads ---------------------------------------------------------
#
# The threaded driver (:mod:`evstereo.sim.threaded`) splits the pixels into blocks, one per
# thread. :func:`run_block` lists and emits a block's events over a run of frames into the
# block's own stretch of scratch; :func:`sort_frames` then sorts each frame's events of all
# blocks, in block order, into the output (the frames shared out between the threads). The
# concatenation of the blocks' lists in block order is the single-threaded emission order, and
# both sorts are stable, so the bytes are those of :func:`run_frames`.


@numba.njit(cache=True, nogil=True)
def run_block(
    x, log_x, t_us, f, phase, j, m, n, p0, p1, filter_on, gain255, gain20, leak_on, leak_old,
    leak_new, rebase, log_knee, knee, log_slope, log_state, ref, c_on, c_off, leak_slope,
    last_us, refractory_us, xy_table, d0s, d1s, crossing, s_xy, s_off, s_pol, frame_end,
    noise_start, noise_xy, noise_off, noise_pol,
):  # fmt: skip
    """The unsorted events of the pixels ``p0..p1`` over the frames ``f..T``
    (:func:`frame_events`), appended to ``s_*`` after its first ``n``; resumable where it
    stopped.

    Args:
        frame_end: ``(T,)`` int64 output: the number of events in ``s_*`` once frame ``f`` is
            in (the block's events of frame ``f`` are ``s_*[frame_end[f - 1]:frame_end[f]]``).
        noise_start, noise_xy, noise_off, noise_pol: the shot noise, appended after each frame's
            emitted events (pass it to the last block only, empty to the others).
        The rest: as in :func:`run_frames`; ``n`` counts the events in ``s_*``, over frames.

    Returns:
        ``(status, f, phase, j, m, n)``: :data:`DONE`, :data:`NEED_SCRATCH` or
        :data:`BAD_VALUES`, and the resume point.
    """
    at = slice(p0, p1)
    log_state, ref, c_on, c_off = log_state[at], ref[at], c_on[at], c_off[at]
    leak_slope, last_us, xy_table = leak_slope[at], last_us[at], xy_table[at]
    while f < x.shape[0]:
        t0 = t_us[f]
        k0, k1 = noise_start[f], noise_start[f + 1]
        status, phase, j, m, n = frame_events(
            x[f, at], log_x[f, at], log_knee, log_state, ref, c_on, c_off, leak_slope, knee,
            log_slope, filter_on, gain255[f], gain20[f], leak_on, leak_old[f], leak_new[f],
            rebase[f], last_us, refractory_us, xy_table, t0, t_us[f + 1] - t0, d0s, d1s,
            crossing, s_xy, s_off, s_pol, phase, j, m, n, noise_xy[k0:k1], noise_off[k0:k1],
            noise_pol[k0:k1],
        )  # fmt: skip
        if status != DONE:
            return status, f, phase, j, m, n
        frame_end[f] = n
        f += 1
    return DONE, f, phase, j, m, n


@numba.njit(cache=True, nogil=True)
def sort_frames(
    f0, f1, t_us, starts, s_xy, s_off, s_pol, counts, perm, out_x, out_y, out_t, out_p, out_at,
):  # fmt: skip
    """Frames ``f0..f1``: the events of every block, in block order, stably sorted by time
    offset into ``out_*[out_at[f]:out_at[f + 1]]`` (:func:`sort_interval`).

    Args:
        starts: ``(B, T + 1)`` int64: block ``b``'s events of frame ``f`` are
            ``s_*[starts[b, f]:starts[b, f + 1]]``.
        counts, perm: scratch of this thread (see :func:`sort_interval`), ``perm`` of at least
            the largest frame's event count.
        out_at: ``(T + 1,)`` int64 output positions of the frames.
    """
    for f in range(f0, f1):
        sort_interval(
            s_xy, s_off, s_pol, starts[:, f], starts[:, f + 1], t_us[f + 1] - t_us[f], t_us[f],
            counts, perm, out_x, out_y, out_t, out_p, out_at[f],
        )  # fmt: skip
