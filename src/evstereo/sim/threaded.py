"""The numba backend of :class:`evstereo.sim.EventSimulator` on several threads.

The pixels are split into contiguous blocks, one per thread. Over a run of frames each thread
takes the log of its block (numpy, which releases the GIL), lists and emits the block's events
(:func:`kernels.run_block`, which releases it too) into its own stretch of a shared scratch;
then the frames are shared out between the threads, each sorting the events of all blocks of
its frames into their place in the output (:func:`kernels.sort_frames`). Two hand-offs per run
of frames. The bytes are the single-threaded kernels' (see :mod:`evstereo.sim.kernels`).

Block edges follow the work: after each run they move so that every block's estimated cost
(pixels plus events, weighted by their measured costs) is the same, assuming the events of the
last run spread evenly inside each block. Edges stay on 16-pixel boundaries, so two threads
never write one cache line of the per-pixel state.

The threads are a process-wide pool, started on first use and started again in a forked child
(a fork copies no threads).

Glossary: ``B`` blocks, ``P`` pixels, ``T`` frames of a run.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from evstereo.sim import kernels

PIXEL_COST = 0.3
"""The cost of one pixel of one frame (log and crossing pass) in units of one event's cost
(emission and sort), measured on the benchmark input; used to place the block edges."""

MIN_WORK = 1 << 18
"""Pixel-frames below which a call stays on one thread (two thread hand-offs cost about as
much as this many pixel-frames of work)."""

RUN_PIXEL_FRAMES = 1 << 21
"""Pixel-frames per run of :meth:`EventSimulator.simulate` on several threads (each run costs
two hand-offs between threads, some 0.1 ms each on a virtual machine)."""

_ALIGN = 16  # pixels per edge step: 64 bytes of float32 state

_pool_lock = threading.Lock()
_pool: tuple[int, int, ThreadPoolExecutor] | None = None  # (pid, workers, pool)


def available_cores() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def parallel(work: Callable[[int], None], items: Sequence[int]) -> None:
    """``work(item)`` for every item: the first on the calling thread, the others on the
    pool's threads; returns once all are done, raising the first error."""
    if len(items) == 1:
        work(items[0])
        return
    futures = [_workers(len(items) - 1).submit(work, item) for item in items[1:]]
    try:
        work(items[0])
    finally:
        errors = [f.exception() for f in futures]  # waits for every one
    for error in errors:
        if error is not None:
            raise error


def _workers(n: int) -> ThreadPoolExecutor:
    global _pool
    with _pool_lock:
        pid = os.getpid()
        if _pool is None or _pool[0] != pid or _pool[1] < n:
            if _pool is not None and _pool[0] == pid:
                _pool[2].shutdown(wait=False)
            _pool = (pid, n, ThreadPoolExecutor(n, thread_name_prefix="evstereo-sim"))
        return _pool[2]


def balanced_edges(edges: np.ndarray, events: np.ndarray) -> np.ndarray:
    """New block edges ``(B + 1,)`` that give every block the same estimated cost.

    Args:
        edges: ``(B + 1,)`` int64 present edges, ``edges[0] = 0``, ``edges[-1] = P``.
        events: ``(B,)`` events each block emitted in the last run.

    Returns:
        ``(B + 1,)`` int64 edges on multiples of 16 pixels (``P`` excepted), increasing,
        each block at least 16 pixels wide where ``P`` allows.
    """
    n_blocks, n_px = len(events), int(edges[-1])
    widths = np.diff(edges).astype(np.float64)
    cost = PIXEL_COST * widths + np.asarray(events, np.float64)
    if cost.sum() <= 0 or n_px < _ALIGN * n_blocks:
        return edges
    # piecewise-linear cumulative cost over the pixels, inverted at equal shares
    cum = np.concatenate([[0.0], np.cumsum(cost)])
    targets = cum[-1] * np.arange(1, n_blocks) / n_blocks
    inner = np.interp(targets, cum, edges.astype(np.float64))
    inner = np.round(inner / _ALIGN).astype(np.int64) * _ALIGN
    last = (n_px - 1) // _ALIGN * _ALIGN  # the highest edge that leaves the last block a pixel
    for k in range(n_blocks - 1):  # every block at least one step wide
        inner[k] = max(inner[k], (inner[k - 1] if k else 0) + _ALIGN)
    for k in range(n_blocks - 2, -1, -1):
        inner[k] = min(inner[k], (inner[k + 1] if k < n_blocks - 2 else last + _ALIGN) - _ALIGN)
    return np.concatenate([[0], inner, [n_px]]).astype(np.int64)


def even_edges(n_px: int, n_blocks: int) -> np.ndarray:
    """``(B + 1,)`` edges of ``B`` blocks of about equal width (multiples of 16 pixels)."""
    inner = np.round(np.arange(1, n_blocks) * n_px / n_blocks / _ALIGN).astype(np.int64)
    return balanced_edges(
        np.concatenate([[0], inner * _ALIGN, [n_px]]).astype(np.int64), np.zeros(n_blocks)
    )


class BlockScratch:
    """Buffers of one stream on several threads: per block the candidate lists ``(P,)`` and a
    stretch of ``cap`` unsorted events in shared arrays (block ``b`` at ``b * cap``), per
    thread the sort's counts and permutation, and the logs of a run of frames."""

    def __init__(self, n_px: int, n_blocks: int) -> None:
        self.n_px, self.n_blocks = n_px, n_blocks
        self.edges = even_edges(n_px, n_blocks)
        self.cand = [np.empty(n_px, np.uint32) for _ in range(n_blocks)]
        self.d0 = [np.empty(n_px, np.float32) for _ in range(n_blocks)]
        self.d1 = [np.empty(n_px, np.float32) for _ in range(n_blocks)]
        self.cap = max(4096, n_px // 2)
        self.xy = np.empty(n_blocks * self.cap, np.uint32)
        self.off = np.empty(n_blocks * self.cap, np.uint32)
        self.pol = np.empty(n_blocks * self.cap, np.int8)
        self.counts = [np.empty((1 << 16) + 2, np.int64) for _ in range(n_blocks)]
        self.perm = [np.empty(0, np.uint32) for _ in range(n_blocks)]
        self._logs = np.empty((0, n_px), np.float32)

    def logs(self, n_frames: int) -> np.ndarray:
        """A ``(n_frames, P)`` float32 buffer for the frames' logs."""
        if len(self._logs) < n_frames:
            self._logs = np.empty((n_frames, self.n_px), np.float32)
        return self._logs[:n_frames]

    def block(self, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Block ``b``'s stretch of the unsorted events (views)."""
        at = slice(b * self.cap, (b + 1) * self.cap)
        return self.xy[at], self.off[at], self.pol[at]

    def grow(self, used: Sequence[int]) -> None:
        """Double every block's stretch, keeping the first ``used[b]`` events of block ``b``."""
        cap = 2 * self.cap
        arrays = []
        for old in (self.xy, self.off, self.pol):
            new = np.empty(self.n_blocks * cap, old.dtype)
            for b, n in enumerate(used):
                new[b * cap : b * cap + n] = old[b * self.cap : b * self.cap + n]
            arrays.append(new)
        self.xy, self.off, self.pol = arrays
        self.cap = cap

    def perm_for(self, b: int, n: int) -> np.ndarray:
        if self.perm[b].size < n:
            self.perm[b] = np.empty(max(n, 2 * self.perm[b].size), np.uint32)
        return self.perm[b]


def frame_shares(counts: np.ndarray, n_threads: int) -> list[tuple[int, int]]:
    """Contiguous frame ranges ``[(f0, f1), ...]`` (at most ``n_threads``, none empty) with
    about equal numbers of events (``counts``: ``(T,)`` events per frame)."""
    n_frames = len(counts)
    if n_frames <= 1 or n_threads <= 1:
        return [(0, n_frames)]
    cum = np.concatenate([[0], np.cumsum(counts, dtype=np.float64) + np.arange(1, n_frames + 1)])
    cuts = np.searchsorted(cum, cum[-1] * np.arange(1, n_threads) / n_threads)
    cuts = np.unique(np.clip(cuts, 1, n_frames - 1))
    bounds = [0, *cuts.tolist(), n_frames]
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def run(sim, x: np.ndarray, times: np.ndarray, out: tuple, total: int, capacity) -> tuple:
    """:meth:`EventSimulator._run_numba` on ``sim._blocks.n_blocks`` threads: the same
    arguments, the same result, the same bytes."""
    s, c = sim._blocks, sim.config
    n_blocks, n_frames = s.n_blocks, len(x)
    logs = s.logs(n_frames)
    gain255, gain20, leak_old, leak_new, rebase = sim._interval_params(times)
    noise = sim._noise_events(times)
    no_noise = (np.zeros(n_frames + 1, np.int64), *(a[:0] for a in noise[1:]))
    frame_end = np.zeros((n_blocks, n_frames), np.int64)
    resume = [(0, 0, 0, 0, 0)] * n_blocks
    status = [kernels.DONE] * n_blocks
    logged = [False] * n_blocks
    edges = s.edges

    def emit(b: int) -> None:
        p0, p1 = int(edges[b]), int(edges[b + 1])
        if not logged[b]:
            with np.errstate(divide="ignore"):  # ln(0) = -inf is replaced below the knee
                np.log(x[:, p0:p1], out=logs[:, p0:p1])
            logged[b] = True
        st, *res = kernels.run_block(
            x, logs, times, *resume[b], p0, p1, c.cutoff_hz > 0, gain255, gain20,
            sim._has_leak, leak_old, leak_new, rebase, sim._log_knee, sim._knee,
            sim._log_slope, sim._log, sim._ref, sim._c_on, sim._c_off, sim._leak_slope,
            sim._last_us, int(c.refractory_us), sim._xy, s.cand[b], s.d0[b], s.d1[b],
            *s.block(b), frame_end[b], *(noise if b == n_blocks - 1 else no_noise),
        )  # fmt: skip
        status[b], resume[b] = st, tuple(res)

    pending = list(range(n_blocks))
    while pending:
        parallel(emit, pending)
        bad = [b for b in pending if status[b] == kernels.BAD_VALUES]
        if bad:  # the state moved already, the stream must be reset
            sim._started = False
            sim._check_values(x[resume[bad[0]][0]], "frame")  # raises, naming the values
            raise AssertionError("unreachable: the kernel found values outside [0, 1]")
        pending = [b for b in pending if status[b] == kernels.NEED_SCRATCH]
        if pending:
            s.grow([r[4] for r in resume])

    per_block = np.diff(frame_end, axis=1, prepend=0)  # (B, T) events per frame
    counts = per_block.sum(axis=0)
    out_at = total + np.concatenate([[0], np.cumsum(counts)])
    needed = int(out_at[-1])
    if needed > out[0].size:
        cap = capacity(needed, n_frames - 1, out[0].size)
        out = tuple(grown(a, total, cap) for a in out)
    starts = np.concatenate([np.zeros((n_blocks, 1), np.int64), frame_end], axis=1)
    starts += (np.arange(n_blocks, dtype=np.int64) * s.cap)[:, None]
    largest = int(counts.max(initial=0))

    def sort(k: int) -> None:
        f0, f1 = shares[k]
        kernels.sort_frames(
            f0, f1, times, starts, s.xy, s.off, s.pol, s.counts[k], s.perm_for(k, largest),
            *out, out_at,
        )  # fmt: skip

    shares = frame_shares(counts, n_blocks)
    parallel(sort, list(range(len(shares))))
    s.edges = balanced_edges(edges, frame_end[:, -1])
    sim._t_us = int(times[-1])
    return out, needed


def grown(a: np.ndarray, n: int, cap: int) -> np.ndarray:
    """A new array of ``cap`` elements of ``a``'s dtype starting with ``a[:n]`` (not
    ``ndarray.resize``, which zero-fills the new capacity: it would touch all of it)."""
    b = np.empty(cap, a.dtype)
    b[:n] = a[:n]
    return b
