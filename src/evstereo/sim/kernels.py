"""Compiled (numba) kernels of :class:`evstereo.sim.EventSimulator`'s ``"numba"`` backend.

The pixels are cut into contiguous blocks, independent over the whole stream, each run by one
thread at a time (the kernels release the GIL). Per frame interval a block makes one pass over
its pixels that lists the crossing ones, one pass over those that emits their events into
the block's buffers (the caller grows them when the pass stops for room) and counts them per
microsecond offset. From the blocks' counts the caller computes every event's place in a
stable counting sort of the blocks' lists one after the other (block 0 first), and each block
then writes its events there: the order of one block over all pixels (by time, ties in pixel
order), whatever the blocks. The arithmetic is the numpy reference path's,
operation for operation in float32 (fastmath off, so no reassociation and no fused
multiply-adds), so the two backends give the same bytes. The log response is computed by numpy
outside the kernel and passed in (numpy's vectorised ``log`` and the C library's ``logf`` may
differ in the last bit; numpy's is also faster). Over all pixels rather than only those that may
cross (the numpy path's trick for the ``clean`` settings): per candidate, the intensity bounds
cost two scalar ``exp`` calls, more than numpy's log of the whole frame. The two paths give the
same events.

The kernels modify the state arrays they are given (they are internal, not pure functions).
Compiled on first use and cached under ``__pycache__`` (``cache=True``).

Glossary: ``P`` pixels (``H * W``, row-major flat index), ``E`` events.
"""

from __future__ import annotations

import numba
import numpy as np

_TINY = np.float32(1e-12)


@numba.njit(cache=True, nogil=True)
def find_crossings(
    x, log_x, log_knee, log_state, ref, c_on, c_off, leak_slope, knee, log_slope,
    filter_on, gain255, gain20, leak_on, leak_old, leak_new, rebase, cand, d0_out, d1_out,
):  # fmt: skip
    """Pass 1 over all pixels: the new (filtered) log intensity and its difference to the
    reference; lists the crossing pixels.

    Args:
        x: ``(P,)`` float32 frame (linear intensity).
        log_x: ``(P,)`` float32 ``ln(x)`` computed by numpy (``-inf`` at 0 is fine).
        log_knee: float32 ``ln(knee)`` computed by numpy; used below the knee, so that
            ``ln(max(x, knee))`` is the numpy path's value.
        log_state: ``(P,)`` float32 previous (filtered) log; overwritten with the new one.
        ref: ``(P,)`` float32 references; the leak drift is folded in when ``rebase``.
        c_on, c_off: ``(P,)`` float32 thresholds (positive).
        leak_slope: ``(P,)`` float32 drift of the reference, log units per second.
        knee, log_slope: the response's knee and slope below it (float32).
        filter_on, gain255, gain20: low-pass filter, ``eps = min(1, gain255 x + gain20)``.
        leak_on, leak_old, leak_new, rebase: leak drift, ``leak_slope * leak_old`` /
            ``leak_new`` at the interval's ends (float32 seconds since the last rebase).
        cand, d0_out, d1_out: ``(P,)`` outputs: flat index, difference to the reference at the
            interval's start and end (float32), of each crossing pixel, in pixel order.

    Returns:
        ``(K, in_range)``: the number of crossing pixels, and whether every ``x`` lies in
        ``[0, 1]`` (false for NaN), checked here so the frame is read once.
    """
    one = np.float32(1.0)
    zero = np.float32(0.0)
    n = 0
    in_range = True
    for i in range(x.size):
        xi = x[i]
        in_range &= (xi >= zero) & (xi <= one)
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
        # branch-free compaction: every pixel is written at slot n, which only a crossing
        # pixel keeps
        cand[n] = i
        d0_out[n] = d0
        d1_out[n] = diff
        n += (diff >= c_on[i]) | (diff <= -c_off[i])
    return n, in_range


@numba.njit(cache=True, nogil=True)
def emit_events(
    cand, d0s, d1s, n_cand, ref, c_on, c_off, last_us, refractory_us, t0, dt_us, xy_table,
    out_xy, out_off, out_pol, j_start, n_out,
):  # fmt: skip
    """Pass 2 over the crossing pixels ``j_start..n_cand`` (from :func:`find_crossings`): their
    events, in pixel order then crossing order, and the moves of their references.

    Event ``k`` (``k = 1..floor(d1 / C)``, ``C`` the signed threshold) of a pixel is at
    ``rint((k C - d0) / (d1 - d0) dt_us)`` µs after ``t0``, clipped to ``[0, dt_us]``; with
    ``refractory_us > 0`` an event closer than that to the pixel's last emitted one (``last_us``,
    int64 µs, updated) is dropped. Writes the pixel's ``xy_table`` entry (uint32
    ``x | y << 16``), offset (int64 µs) and polarity (int8, ±1) at ``out_*[n_out:]``; stops
    before a pixel whose events would not fit.

    Returns:
        ``(next candidate, n_out)``.
    """
    cap = out_xy.size
    dt_f = np.float32(dt_us)
    zero = np.float32(0.0)
    for j in range(j_start, n_cand):
        i = cand[j]
        xy = xy_table[i]
        d0 = d0s[j]
        d1 = d1s[j]
        up = d1 > zero
        # selects rather than branches: the sign is unpredictable
        con = c_on[i]
        neg_coff = -c_off[i]
        step = con if up else neg_coff
        count_f = np.floor(d1 / step)
        count = np.int64(count_f)
        if n_out + count > cap:
            return j, n_out
        ref[i] = ref[i] + count_f * step
        denom = d1 - d0
        denom_on = max(denom, _TINY)
        denom_off = min(denom, -_TINY)
        denom = denom_on if up else denom_off
        pol = np.int8(up) * np.int8(2) - np.int8(1)
        per_unit = dt_f / denom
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
            out_xy[n_out] = xy
            out_off[n_out] = o
            out_pol[n_out] = pol
            n_out += 1
        if refractory_us > 0:
            last_us[i] = last
    return n_cand, n_out


@numba.njit(cache=True, nogil=True)
def block_events(
    x, log_x, p0, p1, log_knee, log_state, ref, c_on, c_off, leak_slope, knee, log_slope,
    filter_on, gain255, gain20, leak_on, leak_old, leak_new, rebase, last_us, refractory_us,
    t0, dt_us, xy_table, bin_start, keyed, hist, cand, d0s, d1s, out_xy, out_off, out_pol,
    ends, f, f_end, j, n_cand, n_out,
):  # fmt: skip
    """The events of the pixels ``p0..p1`` (one block) over frame intervals ``f..f_end`` of a
    chunk: per interval :func:`find_crossings` then :func:`emit_events` on the block's slices,
    then the histogram of the interval's offsets. Resumable: it stops when the event buffers
    are full or a frame is out of range, and the caller continues from what it returns.

    Args:
        x: ``(F, P)`` float32 frames of the chunk (the intervals' end frames).
        log_x: ``(P,)`` float32 numpy's ``ln`` of frame ``f`` (of this block's pixels at
            least), so that the caller runs one interval per call (``f_end = f + 1``) and
            the log stays in cache.
        p0, p1: the block's pixel range.
        log_knee ... log_slope: as in :func:`find_crossings`; the state arrays are ``(P,)``
            (all pixels), only ``p0..p1`` is read and written.
        gain255, gain20, leak_old, leak_new: ``(F,)`` float32 per interval; ``rebase``
            ``(F,)`` bool.
        last_us, refractory_us: as in :func:`emit_events`.
        t0, dt_us: ``(F,)`` int64 µs, each interval's start and length.
        bin_start: ``(F,)`` int64, the interval's first bin in ``hist``; ``keyed`` ``(F,)``
            bool: bins by offset (``dt_us + 2`` bins) or one bin for all its events.
        hist: ``(bins,)`` int64 (this block's row, zeroed by the caller): event counts.
        cand, d0s, d1s: ``(p1 - p0,)`` scratch of the crossing pixels (kept across a stop).
        out_xy, out_off, out_pol: the block's event buffers (``xy_table`` entries, offsets,
            polarities), all intervals one after the other.
        ends: ``(F,)`` int64 output, end of each interval's events in the buffers.
        f, j, n_cand, n_out: where to continue (``j < 0``: the interval's crossings are not
            listed yet; else ``n_cand`` of them are, from candidate ``j`` on).
        f_end: the interval to stop before.

    Returns:
        ``(f, j, n_cand, n_out, status)``: ``status`` 0 done (``f == f_end``), 1 buffers full,
        2 frame ``f`` holds values outside ``[0, 1]`` (or NaN; its state moved already).
    """
    ref_b = ref[p0:p1]
    c_on_b = c_on[p0:p1]
    c_off_b = c_off[p0:p1]
    last_b = last_us[p0:p1]
    xy_b = xy_table[p0:p1]
    log_b = log_state[p0:p1]
    slope_b = leak_slope[p0:p1]
    while f < f_end:
        if j < 0:
            n_cand, in_range = find_crossings(
                x[f, p0:p1], log_x[p0:p1], log_knee, log_b, ref_b, c_on_b, c_off_b,
                slope_b, knee, log_slope, filter_on, gain255[f], gain20[f], leak_on,
                leak_old[f], leak_new[f], rebase[f], cand, d0s, d1s,
            )  # fmt: skip
            if not in_range:
                return f, j, n_cand, n_out, 2
            j = 0
        start = ends[f - 1] if f > 0 else 0
        j, n_out = emit_events(
            cand, d0s, d1s, n_cand, ref_b, c_on_b, c_off_b, last_b, refractory_us, t0[f],
            dt_us[f], xy_b, out_xy, out_off, out_pol, j, n_out,
        )  # fmt: skip
        if j < n_cand:
            return f, j, n_cand, n_out, 1
        ends[f] = n_out
        b0 = bin_start[f]
        if keyed[f]:
            for e in range(start, n_out):
                hist[b0 + out_off[e]] += 1
        else:
            hist[b0] += n_out - start
        f += 1
        j = -1
    return f, j, n_cand, n_out, 0


@numba.njit(cache=True, nogil=True)
def count_bins(off, ends, bin_start, keyed, hist):
    """:func:`block_events`' histogram of events already listed (``off`` int64 µs, interval
    ``f`` at ``ends[f - 1]..ends[f]``) into ``hist`` (int64, added to)."""
    start = 0
    for f in range(ends.size):
        b0 = bin_start[f]
        if keyed[f]:
            for e in range(start, ends[f]):
                hist[b0 + off[e]] += 1
        else:
            hist[b0] += ends[f] - start
        start = ends[f]


@numba.njit(cache=True, nogil=True)
def bin_places(hist, base, pos, first):
    """The slots of a stable counting sort from the blocks' histograms ``hist`` ``(B, bins)``
    int64: ``pos[b, k]`` (int64, same shape) is the first slot of block ``b``'s events in bin
    ``k`` (after all events of earlier bins and of earlier blocks in bin ``k``, from ``base``
    on); ``first`` ``(bins + 1,)`` int64 gets each bin's first slot, then the end."""
    n_blocks, n_bins = hist.shape
    acc = base
    for k in range(n_bins):
        first[k] = acc
        for b in range(n_blocks):
            pos[b, k] = acc
            acc += hist[b, k]
    first[n_bins] = acc


@numba.njit(cache=True, nogil=True)
def scatter_events(xy, off, pol, ends, bin_start, keyed, t0, pos, out_x, out_y, out_t, out_p):
    """Writes one block's events (as listed by :func:`block_events`) at their sorted places:
    an event of interval ``f`` goes to ``pos[bin]`` (its bin as in :func:`block_events`; the
    slot is then advanced), as ``x = xy & 0xFFFF``, ``y = xy >> 16`` (``xy`` uint32),
    ``t = t0[f] + off``, ``p = pol``.

    ``pos`` (int64, per bin, modified) is the first slot of the block's events of that bin:
    the counts of all earlier bins and of the earlier blocks' events in the bin, so blocks
    write disjoint slots, and a stable counting sort of the concatenation (block 0 first) is
    what comes out."""
    start = 0
    for f in range(ends.size):
        b0 = bin_start[f]
        key = keyed[f]
        t_f = t0[f]
        for e in range(start, ends[f]):
            o = off[e]
            b = b0 + o if key else b0
            k = pos[b]
            pos[b] = k + 1
            v = xy[e]
            out_x[k] = np.uint16(v & 0xFFFF)
            out_y[k] = np.uint16(v >> 16)
            out_t[k] = t_f + o
            out_p[k] = pol[e]
        start = ends[f]
