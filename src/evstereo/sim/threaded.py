"""The numba backend of :class:`evstereo.sim.EventSimulator` on several threads.

The pixels are split into contiguous blocks of equal width, :data:`BLOCKS_PER_THREAD` per
thread. Over a run of frames a thread takes a block, takes its log (numpy, which releases the
GIL), and lists and emits its events over all the run's frames (:func:`kernels.run_block`,
which releases it too) into the block's stretch of a shared scratch. Then the threads take
the frames in turn, a few at a time (about :data:`SORT_ITEM_EVENTS` events), each sorting the
events of all blocks of a frame into the frame's place in the output
(:func:`kernels.sort_frames`). Two hand-offs per run of frames. The bytes are the
single-threaded kernels' (see :mod:`evstereo.sim.kernels`).

Block edges lie on 16-pixel boundaries, so two threads never write one cache line of the
per-pixel state. The threads are a process-wide pool, started on first use and started again
in a forked child (a fork copies no threads).

Glossary: ``B`` blocks, ``P`` pixels, ``T`` frames of a run.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from evstereo.sim import kernels

BLOCKS_PER_THREAD = 8
"""Pixel blocks per thread: enough for a thread that ran slow to cost the others little, few
enough that each block's per-pixel state is worth keeping in one core's cache."""

MIN_BLOCK_PX = 4096
"""The narrowest block (fewer blocks on a small sensor): each block costs a Python call."""

SORT_ITEM_EVENTS = 1 << 15
"""Events per item of the sort phase, at least one frame (each item costs a Python call)."""

MIN_WORK = 1 << 18
"""Pixel-frames below which a call stays on one thread (two thread hand-offs cost about as
much as this many pixel-frames of work)."""

RUN_PIXEL_FRAMES = 1 << 21
"""Pixel-frames per run of :meth:`EventSimulator.simulate` on several threads (each run costs
two hand-offs between threads, slow on a virtual machine, where a sleeping vCPU must be
woken)."""

_ALIGN = 16  # pixels per edge step: 64 bytes of float32 state

_pool_lock = threading.Lock()
_pool: tuple[int, int, ThreadPoolExecutor] | None = None  # (pid, workers, pool)


def available_cores() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def parallel(work: Callable[[int], None], n_items: int, n_threads: int) -> None:
    """``work(i)`` for every ``i < n_items`` on ``n_threads`` threads, the calling one included.

    Thread ``k`` starts on the ``k``-th contiguous share of the items, in order (so a pixel
    block tends to stay on one core from run to run, its state in that core's cache), then
    takes the last items of the share with the most left: a thread that ran slow (an uneven
    block, or a core taken by another job) holds the others up by one item at most. Returns
    once every item is done, raising the first error.
    """
    n_threads = max(1, min(n_threads, n_items))
    if n_threads == 1:
        for i in range(n_items):
            work(i)
        return
    bounds = [k * n_items // n_threads for k in range(n_threads + 1)]
    low, high = bounds[:-1], bounds[1:]
    lock = threading.Lock()

    def take(k: int) -> int | None:
        with lock:
            if low[k] < high[k]:
                low[k] += 1
                return low[k] - 1
            most = max(range(n_threads), key=lambda v: high[v] - low[v])
            if low[most] < high[most]:
                high[most] -= 1
                return high[most]
            return None

    def loop(k: int) -> None:
        while (i := take(k)) is not None:
            work(i)

    pool = _workers(n_threads - 1)
    futures = [pool.submit(loop, k) for k in range(1, n_threads)]
    try:
        loop(0)
    finally:
        errors = [f.exception() for f in futures]  # waits for every one
    for error in errors:
        if error is not None:
            raise error


def _workers(n: int) -> ThreadPoolExecutor:
    """The process's pool of at least ``n`` threads: a new one in a forked child (whose copy
    of the parent's pool has no threads) or when more are asked for (a smaller one is dropped,
    not shut down: a caller may still be submitting to it; its threads end once it is
    collected)."""
    global _pool
    with _pool_lock:
        pid = os.getpid()
        if _pool is None or _pool[0] != pid or _pool[1] < n:
            _pool = (pid, n, ThreadPoolExecutor(n, thread_name_prefix="evstereo-sim"))
        return _pool[2]


def block_edges(n_px: int, n_blocks: int) -> np.ndarray:
    """``(B + 1,)`` int64 edges of ``B`` blocks of about equal width, on multiples of 16
    pixels (``P`` excepted), each at least 16 pixels wide (``P >= 16 B``)."""
    steps = np.arange(n_blocks + 1) * (n_px // _ALIGN) // n_blocks
    edges = steps.astype(np.int64) * _ALIGN
    edges[-1] = n_px
    return edges


class BlockScratch:
    """Buffers of one stream on several threads: per pixel block its chunk buffers and a
    stretch of ``cap`` unsorted events in shared arrays (block ``b`` at ``b * cap``), per
    thread the sort's counts and permutation, and the logs of a run of frames.

    Args:
        n_px: pixels ``P``.
        n_blocks: blocks ``B`` (at most ``P // 16``).
    """

    def __init__(self, n_px: int, n_blocks: int) -> None:
        self.n_px, self.n_blocks = n_px, n_blocks
        self.edges = block_edges(n_px, n_blocks)
        self.d0s = [np.empty(kernels.CHUNK, np.float32) for _ in range(n_blocks)]
        self.d1s = [np.empty(kernels.CHUNK, np.float32) for _ in range(n_blocks)]
        self.crossing = [np.zeros(kernels.CHUNK, np.uint8) for _ in range(n_blocks)]
        self.cap = max(4096, n_px // n_blocks)
        self.xy = np.empty(n_blocks * self.cap, np.uint32)
        self.off = np.empty(n_blocks * self.cap, np.uint32)
        self.pol = np.empty(n_blocks * self.cap, np.int8)
        self._sort: dict[int, tuple[np.ndarray, np.ndarray]] = {}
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

    def sort_buffers(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(counts, perm)`` of the calling thread for :func:`kernels.sort_frames`, ``perm``
        of at least ``n`` elements."""
        key = threading.get_ident()
        counts, perm = self._sort.get(key, (np.empty((1 << 16) + 2, np.int64), np.empty(0)))
        if perm.size < n:
            perm = np.empty(max(n, 2 * perm.size), np.uint32)
        self._sort[key] = (counts, perm)
        return counts, perm


def run(sim, x: np.ndarray, times: np.ndarray, out: tuple, total: int, capacity) -> tuple:
    """:meth:`EventSimulator._run_numba` on ``sim.threads`` threads: the same arguments, the
    same result, the same bytes."""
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
            sim._last_us, int(c.refractory_us), sim._xy, s.d0s[b], s.d1s[b], s.crossing[b],
            *s.block(b), frame_end[b], *(noise if b == n_blocks - 1 else no_noise),
        )  # fmt: skip
        status[b], resume[b] = st, tuple(res)

    pending = list(range(n_blocks))
    while pending:
        parallel(lambda k, todo=pending: emit(todo[k]), len(pending), sim.threads)
        bad = [b for b in pending if status[b] == kernels.BAD_VALUES]
        if bad:
            sim._spoilt_by(x[resume[bad[0]][0]])
        pending = [b for b in pending if status[b] == kernels.NEED_SCRATCH]
        if pending:
            s.grow([r[4] for r in resume])

    counts = np.diff(frame_end, axis=1, prepend=0).sum(axis=0)  # (T,) events per frame
    out_at = total + np.concatenate([[0], np.cumsum(counts)])
    needed = int(out_at[-1])
    if needed > out[0].size:
        cap = capacity(needed, n_frames - 1, out[0].size)
        out = tuple(grown(a, total, cap) for a in out)
    starts = np.concatenate([np.zeros((n_blocks, 1), np.int64), frame_end], axis=1)
    starts += (np.arange(n_blocks, dtype=np.int64) * s.cap)[:, None]
    largest = int(counts.max(initial=0))

    # items of whole frames, about SORT_ITEM_EVENTS events each
    cuts = np.searchsorted(out_at - total, np.arange(0, needed - total, SORT_ITEM_EVENTS), "right")
    bounds = np.unique(np.concatenate([[0], np.clip(cuts, 1, n_frames), [n_frames]]))
    bounds = bounds.tolist()

    def sort(k: int) -> None:
        kernels.sort_frames(
            bounds[k], bounds[k + 1], times, starts, s.xy, s.off, s.pol,
            *s.sort_buffers(largest), *out, out_at,
        )  # fmt: skip

    parallel(sort, len(bounds) - 1, sim.threads)
    sim._t_us = int(times[-1])
    return out, needed


def grown(a: np.ndarray, n: int, cap: int) -> np.ndarray:
    """A new array of ``cap`` elements of ``a``'s dtype starting with ``a[:n]`` (not
    ``ndarray.resize``, which zero-fills the new capacity: it would touch all of it)."""
    b = np.empty(cap, a.dtype)
    b[:n] = a[:n]
    return b
