"""A per-pixel event camera simulator on log intensity (the model of ESIM and v2e).

Each pixel keeps a reference level of log intensity. Between two frames its (filtered) log
intensity is taken to change linearly in time; every time the difference to the reference
reaches the pixel's ON threshold (upwards) or OFF threshold (downwards) an event fires, at the
linearly interpolated time, and the reference moves by one threshold. Several events fire when a
change spans several thresholds. On top: per-pixel threshold mismatch, a refractory period, leak
events, shot noise and an intensity-dependent low-pass filter (see :class:`SimulatorConfig`).

Choices (documented in ``docs/simulator.md``):

- Log: v2e's ``lin_log``, ``L = ln(255 I)`` above the knee (20/255), a line through zero below.
- Refractory: an event within ``refractory_us`` of the pixel's last *emitted* event is dropped;
  the reference still moves by the threshold (the pixel's memory follows the signal).
- Leak: the reference drifts down by ``leak_rate * C_on`` per second (ON events on a static
  scene); each pixel starts at a random phase so leak events are not synchronised.
- Shot noise: Poisson events at uniform random times, pixels and polarities; they neither move
  the reference nor obey the refractory period.

Vectorised over pixels: the no-crossing path is a few float32 operations over the frame; only
pixels that cross (``np.flatnonzero``) are visited, their k events generated with
``np.repeat``; the refractory check loops over the event rank within a pixel (a handful of
rounds), never over pixels. The numba backend (the default) splits the pixels into
contiguous blocks run on several threads; its events are the same bytes for any number of
threads and equal the numpy path's (see :meth:`EventSimulator._chunk_events`).
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from evstereo.errors import ConfigError, EventsError, ShapeError
from evstereo.events.container import Events, _trusted
from evstereo.sim import kernels
from evstereo.sim.presets import SimulatorConfig, preset_config

BACKENDS = ("numba", "numpy")
"""Implementations of :class:`EventSimulator`: ``numba`` (compiled kernels, the default) and
``numpy`` (the vectorised reference); the same seed gives the same bytes with either."""

_NEVER_US = np.iinfo(np.int64).min // 4
_REBASE_LEAK_S = 1.0
_WIDEN = 4e-6  # relative widening of the intensity bounds, well above float32 rounding
_TINY = np.float32(1e-12)
_ZERO = np.float32(0.0)
_MIN_BLOCK_PX = 8192  # pixels per block at least: below, a thread costs more than it saves
_BLOCKS_PER_THREAD = 1
_CHUNK_FRAMES = 16  # intervals per pass of the numba backend (two thread hand-offs a pass)
_CHUNK_BINS = 1 << 18  # histogram bins per chunk at most
_MIN_SPEEDUP = 1.25  # threads that do less than this many cores' work per second do not pay
_SOLO_CHUNKS = 16  # passes on the calling thread alone after such a pass, doubled after
_SOLO_CHUNKS_MAX = 1024  # each stall that follows, up to this
_EVENT_COST = 6.0  # an event's work (emit, sort) in units of one pixel's pass (log, compare)
_KEYED_US = 1 << 16  # shorter intervals are sorted by a histogram of their offsets


def lin_log(intensity: np.ndarray, knee: float = 20.0 / 255.0) -> np.ndarray:
    """v2e's log response: ``ln(255 I)`` for ``I >= knee``, ``I ln(255 knee) / knee`` below.

    Args:
        intensity: linear intensity in [0, 1], any shape, float.
        knee: intensity below which the response is linear (0..1 scale, above 1/255).

    Returns:
        float32 array of the input's shape (log units: natural log of 0..255 levels).

    Examples:
        >>> [round(float(v), 4) for v in lin_log(np.array([0.0, 10 / 255, 20 / 255, 1.0]))]
        [0.0, 1.4979, 2.9957, 5.5413]
    """
    x = np.asarray(intensity, dtype=np.float32)
    slope = np.float32(math.log(255.0 * knee) / knee)
    return np.where(x >= knee, np.log(np.maximum(x, knee) * np.float32(255.0)), x * slope)


class EventSimulator:
    """Events from a sequence of intensity frames; batch (:meth:`simulate`) or streaming.

    Args:
        config: the model's parameters.
        height: sensor rows ``H``.
        width: sensor columns ``W``.
        seed: seeds the per-pixel thresholds and leak rates (drawn here) and the noise stream
            (restarted at every :meth:`reset`, so the same seed gives the same bytes).
        backend: ``"numba"`` (compiled kernels, several times faster; the first call in a
            fresh environment compiles them, a few seconds, then they load from the cache) or
            ``"numpy"`` (the reference). Both give identical events.
        threads: threads of the numba backend (``None``: ``os.cpu_count()``): the calling
            one and shared workers. The pixels are split into that many contiguous blocks
            (never of fewer than 8192 pixels: a small sensor runs on the calling thread
            alone), whose edges move between chunks of intervals so that they share the work
            evenly. The events are the same bytes whatever the number.
            Ignored by the numpy backend.

    Raises:
        ShapeError: sensor size outside 1..65535.
        ConfigError: unknown backend, ``threads`` not a positive integer.

    Examples:
        >>> sim = EventSimulator.from_preset("clean", 2, 3, seed=0)
        >>> frames = np.linspace(0.2, 0.8, 4, dtype=np.float32)[:, None, None] * np.ones((4, 2, 3))
        >>> ev = sim.simulate(frames, np.array([0, 1000, 2000, 3000]))
        >>> ev.sensor_size, bool(np.all(ev.p == 1))
        ((2, 3), True)
    """

    def __init__(
        self,
        config: SimulatorConfig,
        height: int,
        width: int,
        seed: int = 0,
        *,
        backend: str = "numba",
        threads: int | None = None,
    ) -> None:
        if threads is not None and (
            isinstance(threads, bool) or not isinstance(threads, int) or threads < 1
        ):
            raise ConfigError(f"threads must be a positive integer or None, got {threads!r}")
        if int(height) <= 0 or int(width) <= 0 or height > 65535 or width > 65535:
            raise ShapeError(f"sensor size must be in 1..65535, got {height}x{width}")
        if backend not in BACKENDS:
            raise ConfigError(
                f"unknown simulator backend {backend!r}; known backends: {list(BACKENDS)}"
            )
        self.config = config
        self.backend = backend
        self.threads = (os.cpu_count() or 1) if threads is None else threads
        self._min_block_px = _MIN_BLOCK_PX
        self._blocks_per_thread = _BLOCKS_PER_THREAD
        # per kind of pass (0: events, with a previous chunk's writes; 1: writes only): the
        # passes left on the calling thread alone (threads did not pay), the next such run
        self._solo, self._solo_run = [0, 0], [_SOLO_CHUNKS, _SOLO_CHUNKS]
        self.height, self.width, self.seed = int(height), int(width), int(seed)
        params_seq, self._noise_seq = np.random.SeedSequence(self.seed).spawn(2)
        rng = np.random.default_rng(params_seq)
        n = self.height * self.width
        c = config
        self._c_on = np.maximum(rng.normal(c.threshold_on, c.threshold_sigma, n), c.min_threshold)
        self._c_off = np.maximum(rng.normal(c.threshold_off, c.threshold_sigma, n), c.min_threshold)
        self._c_on = self._c_on.astype(np.float32)
        self._c_off = self._c_off.astype(np.float32)
        self._neg_c_off = -self._c_off
        leak = c.leak_rate_hz * (1.0 + c.leak_jitter_fraction * rng.standard_normal(n))
        # drift of the reference, log units per second
        self._leak_slope = (np.maximum(leak, 0.0) * self._c_on).astype(np.float32)
        self._has_leak = c.leak_rate_hz > 0
        # without filter and leak a pixel's state is a fixed intensity interval: fast path
        self._bounded = not self._has_leak and c.cutoff_hz == 0
        self._knee = np.float32(c.log_knee)
        self._log_slope = np.float32(math.log(255.0 * c.log_knee) / c.log_knee)
        # numpy's float32 ln(knee), the numpy path's value below the knee (a full SIMD block)
        self._log_knee = np.log(np.full(64, self._knee, np.float32))[0]
        self._empty = Events.empty(self.height, self.width)
        self._row, self._col = (
            a.reshape(-1).astype(np.uint16) for a in np.indices((self.height, self.width))
        )
        self._xy = self._col.astype(np.uint32) | (self._row.astype(np.uint32) << 16)
        self._started = False

    @classmethod
    def from_preset(
        cls,
        name: str,
        height: int,
        width: int,
        seed: int = 0,
        *,
        backend: str = "numba",
        threads: int | None = None,
        **overrides: object,
    ) -> EventSimulator:
        """A simulator with the settings of preset ``name`` (``clean``, ``noisy``,
        ``v2e_default``), fields replaced by ``overrides``, on ``backend`` with ``threads``.

        Raises:
            ConfigError: unknown preset, override, backend or bad ``threads``.
        """
        config = preset_config(name, **overrides)
        return cls(config, height, width, seed, backend=backend, threads=threads)

    @property
    def thresholds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-pixel ``(C_on, C_off)``, each float32 ``(H, W)`` (copies)."""
        shape = (self.height, self.width)
        return self._c_on.reshape(shape).copy(), self._c_off.reshape(shape).copy()

    @property
    def n_blocks(self) -> int:
        """Pixel blocks of the numba backend: one per thread (taken in turn by the threads
        that are free), one if ``threads`` is 1, fewer on a small sensor."""
        if self.threads == 1:
            return 1
        blocks = self.threads * self._blocks_per_thread
        return max(1, min(blocks, self.height * self.width // self._min_block_px))

    # --- streaming ---------------------------------------------------------------------

    def reset(self, first_frame: np.ndarray, t_us: int) -> None:
        """Start a stream at ``first_frame`` (``(H, W)`` float, linear intensity in [0, 1])
        taken at ``t_us`` microseconds; the references start at its log intensity.

        Raises:
            ShapeError: wrong shape or dtype, NaN, or values outside [0, 1].
        """
        frame = self._check_frame(first_frame, "first_frame")
        self._rng = np.random.default_rng(self._noise_seq)
        x = frame.reshape(-1)
        self._log = self._shifted_log(x)
        self._ref = self._log.copy()
        if self._has_leak:  # random phase: each pixel is somewhere inside its leak cycle
            self._ref -= self._rng.random(self._ref.size, dtype=np.float32) * self._c_on
        if self._bounded and self.backend == "numpy":
            self._x_prev = x.copy()
            self._hi = np.empty_like(x)
            self._lo = np.empty_like(x)
            self._update_bounds(slice(None))
        self._last_us = np.full(self._ref.size, _NEVER_US, dtype=np.int64)
        self._leak_s = 0.0
        self._t_us = int(t_us)
        if self.backend == "numba":
            n_blocks = self.n_blocks
            edges = [x.size * b // n_blocks for b in range(n_blocks + 1)]
            if len(getattr(self, "_blocks", ())) == n_blocks:  # keep the grown buffers
                for b, blk in enumerate(self._blocks):
                    blk.move(edges[b], edges[b + 1])
            else:
                self._blocks = [_Block(edges[b], edges[b + 1]) for b in range(n_blocks)]
                self._log_x = np.empty(x.size, np.float32)
            self._block_events: list[int] | None = None  # per block, in the last chunk
        self._started = True

    def step(self, frame: np.ndarray, t_us: int) -> Events:
        """Advance the stream to ``frame`` (``(H, W)`` float in [0, 1]) at ``t_us``.

        Returns:
            the events in ``(t_prev, t_us]`` (timestamps rounded to whole microseconds, a
            crossing at the interval's very start may round to ``t_prev``), sorted by time.

        Raises:
            EventsError: :meth:`reset` was not called or ``t_us`` does not increase.
            ShapeError: wrong shape or dtype, NaN, or values outside [0, 1].
        """
        if not self._started:
            raise EventsError("call reset(first_frame, t_us) before step(frame, t_us)")
        # the numba kernel checks the values itself, during its pass
        frame = self._check_frame(frame, "frame", values=self.backend == "numpy")
        if int(t_us) <= self._t_us:
            raise EventsError(f"frame times must increase: got t_us={int(t_us)} after {self._t_us}")
        return self._step(frame.reshape(-1), int(t_us))

    # --- batch -------------------------------------------------------------------------

    def simulate(self, frames: np.ndarray, times_us: np.ndarray) -> Events:
        """Events of a whole sequence: :meth:`reset` on the first frame, :meth:`step` on the
        rest (so the output equals the streaming form's, byte for byte).

        Args:
            frames: ``(T, H, W)`` float, linear intensity in [0, 1].
            times_us: ``(T,)`` integer microseconds, strictly increasing.

        Returns:
            Events sorted by time on the ``H`` x ``W`` sensor.

        Raises:
            ShapeError: shapes disagree, wrong dtype, NaN, or values outside [0, 1].
            EventsError: times not integers or not strictly increasing.
        """
        frames = np.asarray(frames)
        if frames.ndim != 3 or frames.shape[1:] != (self.height, self.width):
            raise ShapeError(
                f"frames must have shape (T, {self.height}, {self.width}), got {frames.shape}"
            )
        times = _check_times(times_us, len(frames))
        self._check_values(frames, "frames", values=self.backend == "numpy")  # numba: per frame
        if frames.dtype != np.float32:
            frames = frames.astype(np.float32)
        self.reset(frames[0], int(times[0]))
        if self.backend == "numba":
            return self._simulate_numba(frames, times)
        parts = [self._step(frames[i].reshape(-1), int(times[i])) for i in range(1, len(frames))]
        parts = [p for p in parts if len(p)]
        if not parts:
            return self._empty
        return _trusted(
            *(np.concatenate([getattr(p, f) for p in parts]) for f in "xytp"),
            self.height,
            self.width,
        )

    # --- internals -----------------------------------------------------------------------

    def _shifted_log(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``lin_log(x) + ln(knee)`` in float32: the same response up to a constant, which
        cancels in every difference, with one operation less."""
        out = np.maximum(x, self._knee, out=out)
        np.log(out, out=out)
        low = np.minimum(x, self._knee)
        low *= self._log_slope
        out += low
        return out

    def _bound(self, level: np.ndarray, widen: float) -> np.ndarray:
        """The intensity whose :meth:`_shifted_log` is ``level``, times ``1 + widen``.

        The inverse of the (concave) response is the larger of its two pieces' extensions:
        ``exp(level - s k)`` above the knee and the line ``(level - ln k) / s`` below it.
        """
        knee, slope = float(self._knee), float(self._log_slope)
        above = level - np.float32(slope * knee - math.log1p(widen))
        np.exp(above, out=above)
        below = level - np.float32(math.log(knee))
        below *= np.float32((1.0 + widen) / slope)
        return np.maximum(above, below, out=above)

    def _update_bounds(self, idx: np.ndarray | slice) -> None:
        """Intensity bounds of the pixels ``idx``: outside ``(lo, hi)`` a pixel may cross.
        Widened by a relative :data:`_WIDEN` so rounding never hides a crossing (candidates are then
        checked exactly in the log domain)."""
        ref = self._ref[idx]
        self._hi[idx] = self._bound(ref + self._c_on[idx], -_WIDEN)
        self._lo[idx] = self._bound(ref - self._c_off[idx], _WIDEN)

    def _step(self, x: np.ndarray, t_us: int) -> Events:
        if self.backend == "numba":
            return self._step_numba(x, t_us)
        t0, dt_us = self._t_us, t_us - self._t_us
        if self._bounded:
            idx, ref, d0, d1 = self._candidates_bounded(x)
        else:
            idx, ref, d0, d1 = self._candidates_log(x, dt_us * 1e-6)
        signal = self._crossings(idx, ref, d0, d1, t0, dt_us) if idx.size else None
        noise = self._shot_noise(t0, dt_us) if self.config.shot_noise_rate_hz > 0 else None
        self._t_us = t_us
        parts = [p for p in (signal, noise) if p is not None and len(p[0])]
        if not parts:
            return self._empty
        if len(parts) == 1:
            pix, off, pol = parts[0]
        else:
            pix, off, pol = (np.concatenate([a[i] for a in parts]) for i in range(3))
        key = off.astype(np.uint16) if dt_us < 65536 else off  # uint16: radix sort
        order = np.argsort(key, kind="stable")
        pix = pix[order]
        return _trusted(
            self._col[pix],
            self._row[pix],
            off[order] + t0,
            pol[order],
            self.height,
            self.width,
        )

    def _candidates_bounded(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """No filter, no leak: compare intensities with the per-pixel bounds (two float32
        comparisons per pixel), then take logs of the candidates only."""
        cross = x >= self._hi
        cross |= x <= self._lo
        idx = np.flatnonzero(cross)
        ref = self._ref[idx]
        d1 = self._shifted_log(x[idx]) - ref
        d0 = self._shifted_log(self._x_prev[idx]) - ref
        np.copyto(self._x_prev, x)
        return idx, ref, d0, d1  # a candidate inside its thresholds gets count 0, dropped later

    def _candidates_log(self, x: np.ndarray, dt_s: float) -> tuple[np.ndarray, ...]:
        """General path: log of every pixel, the low-pass filter, the leak drift."""
        c = self.config
        log_new = self._shifted_log(x)
        if c.cutoff_hz > 0:  # first-order low-pass, rate scaled by intensity (v2e)
            gain255, gain20 = _filter_gains(c.cutoff_hz, dt_s)
            eps = x * gain255
            eps += gain20
            np.minimum(eps, np.float32(1.0), out=eps)
            log_new -= self._log
            log_new *= eps
            log_new += self._log
        diff = log_new - self._ref  # (H*W,) difference to the reference at the frame's time
        leak_old = self._leak_s
        if self._has_leak:
            self._leak_s += dt_s
            diff += self._leak_slope * np.float32(self._leak_s)
        cross = diff >= self._c_on
        cross |= diff <= self._neg_c_off
        idx = np.flatnonzero(cross)
        d1 = diff[idx]
        ref = self._ref[idx]
        d0 = self._log[idx] - ref
        if self._has_leak:
            d0 += self._leak_slope[idx] * np.float32(leak_old)
            if self._leak_s > _REBASE_LEAK_S:  # fold the drift into the reference
                self._ref -= self._leak_slope * np.float32(self._leak_s)
                ref = self._ref[idx]
                self._leak_s = 0.0
        self._log = log_new
        return idx, ref, d0, d1

    def _crossings(
        self, idx: np.ndarray, ref: np.ndarray, d0: np.ndarray, d1: np.ndarray, t0: int, dt_us: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Events of the crossing pixels ``idx`` (flat indices) with references ``ref``, whose
        difference to the reference went from ``d0`` to ``d1`` (float32) over the interval:
        pixel, offset in µs from ``t0``, polarity. Moves their references (and bounds, last
        event times)."""
        up = d1 > 0
        c_on, neg_c_off = self._c_on[idx], self._neg_c_off[idx]
        step = np.where(up, c_on, neg_c_off)
        count_f = np.floor(d1 / step)  # number of thresholds crossed (0 for a bound
        # candidate that does not cross), float32
        ref = ref + count_f * step
        self._ref[idx] = ref
        if self._bounded:
            self._hi[idx] = self._bound(ref + c_on, -_WIDEN)
            self._lo[idx] = self._bound(ref + neg_c_off, _WIDEN)
        # event k of a pixel at t0 + dt (k * step - d0) / (d1 - d0), k = 1..count
        denom = d1 - d0  # > 0 for ON, < 0 for OFF crossings; kept away from zero
        denom = np.where(up, np.maximum(denom, _TINY), np.minimum(denom, -_TINY))
        per_unit = np.float32(dt_us) / denom
        pol_px = up.view(np.int8) * np.int8(2) - np.int8(1)
        if count_f.max() <= 1:  # at most one event per pixel: the common case
            pix, pol = idx, pol_px
            off = (step - d0) * per_unit
            if not count_f.all():
                real = count_f > 0
                pix, pol, off = pix[real], pol[real], off[real]
            count = first = None
        else:
            count = count_f.astype(np.int64)
            total = int(count.sum())
            owner = np.repeat(np.arange(idx.size), count)
            first = np.cumsum(count) - count
            rank = (np.arange(1, total + 1) - first[owner]).astype(np.float32)  # k, float32
            pix, pol = idx[owner], pol_px[owner]
            off = (rank * step[owner] - d0[owner]) * per_unit[owner]  # k = 1: as above
        np.rint(off, out=off)
        off = np.clip(off, 0, dt_us, out=off).astype(np.int64)
        if self.config.refractory_us > 0:
            if first is None:
                keep = self._refractory(pix, None, None, off + t0)
            else:
                keep = self._refractory(idx, count, first, off + t0)
            pix, off, pol = pix[keep], off[keep], pol[keep]
        return pix, off, pol

    def _refractory(
        self, idx: np.ndarray, count: np.ndarray | None, first: np.ndarray | None, t: np.ndarray
    ) -> np.ndarray:
        """Boolean mask of the events that respect the refractory period; updates the last
        event time of each pixel. Loops over the event rank within a pixel, not over pixels."""
        period = self.config.refractory_us
        last = self._last_us[idx]
        if first is None:  # one event per pixel
            keep = t - last >= period
            last[keep] = t[keep]
        else:
            keep = np.zeros(len(t), dtype=bool)
            active = np.arange(idx.size)
            for rank in range(int(count.max())):
                active = active[count[active] > rank]
                ev = first[active] + rank
                ok = t[ev] - last[active] >= period
                keep[ev[ok]] = True
                last[active[ok]] = t[ev[ok]]
        self._last_us[idx] = last
        return keep

    def _shot_noise(self, t0: int, dt_us: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Poisson shot noise over all pixels in ``(t0, t0 + dt_us]``: a Poisson total count,
        then uniform pixels, times and polarities (the superposition of per-pixel processes)."""
        rng = self._rng
        n_px = self.height * self.width
        total = int(rng.poisson(self.config.shot_noise_rate_hz * n_px * dt_us * 1e-6))
        pix = rng.integers(0, n_px, total)
        off = rng.integers(1, dt_us + 1, total)
        pol = (rng.integers(0, 2, total) * 2 - 1).astype(np.int8)
        return pix, off, pol

    # --- numba backend --------------------------------------------------------------------

    def _step_numba(self, x: np.ndarray, t_us: int) -> Events:
        plan = self._chunk_events(x.reshape(1, -1), np.array([t_us], np.int64))
        if plan.total == 0:
            return self._empty
        out = _event_arrays(plan.total)
        self._write(self._writer(plan, out, 0))
        return _trusted(*out, self.height, self.width)

    def _simulate_numba(self, frames: np.ndarray, times: np.ndarray) -> Events:
        """The frames after the first (the stream is reset), in chunks of a few intervals, each
        sorted straight into the output arrays. They are allocated at twice the count
        extrapolated from the events so far (``np.empty`` only reserves address space, and
        large arrays get huge pages), regrown when full, and shrunk in place at the end
        (``ndarray.resize``: no copy)."""
        out, total, pending = _event_arrays(0), 0, None
        for i0, i1 in _chunks(np.diff(times)):
            # the previous chunk's events are written during this chunk's pass
            plan = self._chunk_events(frames[i0 + 1 : i1 + 1], times[i0 + 1 : i1 + 1], pending)
            n = plan.total
            if total + n > out[0].size:
                guess = 2 * (total + n) * (len(frames) - 1) // i1
                cap = max(2 * out[0].size, guess, 1 << 16)
                out = tuple(_grown(a, total, cap) for a in out)
            pending = self._writer(plan, out, total)
            total += n
        if pending is not None:
            self._write(pending)
        if total == 0:
            return self._empty
        for a in out:
            a.resize(total, refcheck=False)  # owned, unshared arrays
        return _trusted(*out, self.height, self.width)

    def _chunk_events(
        self, frames: np.ndarray, t_end: np.ndarray, pending: _Writer | None = None
    ) -> _Plan:
        """Pass one over ``F`` frame intervals (``frames`` ``(F, H, W)`` or ``(F, P)`` float,
        the intervals' end frames at ``t_end`` ``(F,)`` int64 µs): each pixel block lists its
        events (signal events in pixel order within an interval) and their histogram by offset,
        concurrently; shot noise is drawn meanwhile, in interval order. Advances the stream.
        With ``pending`` (the previous chunk's :meth:`_writer`), each block first writes its
        events of that chunk out (one hand-off between threads per chunk, not two).

        Raises:
            ShapeError: a frame holds values outside [0, 1] or NaN (the stream must then be
                reset: the state moved already).
        """
        c = self.config
        x = np.ascontiguousarray(frames, dtype=np.float32).reshape(len(t_end), -1)
        n_frames = len(t_end)
        t0 = np.empty(n_frames, np.int64)
        t0[0] = self._t_us
        t0[1:] = t_end[:-1]
        dt_us = t_end - t0
        keyed = dt_us < _KEYED_US
        n_bins = np.where(keyed, dt_us + 1, 1)
        bin_start = np.cumsum(n_bins) - n_bins
        gains = np.zeros((2, n_frames), np.float32)
        leak = np.zeros((2, n_frames), np.float32)  # leak_old, leak_new
        rebase = np.zeros(n_frames, bool)
        for f in range(n_frames):  # the scalars the numpy path computes per interval
            dt_s = int(dt_us[f]) * 1e-6
            if c.cutoff_hz > 0:
                gains[:, f] = _filter_gains(c.cutoff_hz, dt_s)
            leak[0, f] = self._leak_s
            if self._has_leak:
                self._leak_s += dt_s
                rebase[f] = self._leak_s > _REBASE_LEAK_S
            leak[1, f] = self._leak_s
            if rebase[f]:
                self._leak_s = 0.0
        log_x = self._log_x  # (P,): frame by frame, the same (cached) memory
        blocks = self._blocks
        if len(blocks) > 1 and self._block_events is not None:  # share the work evenly
            edges = _balanced_edges([b.p0 for b in blocks] + [x.shape[1]], self._block_events)
            for b, blk in enumerate(blocks):
                blk.move(edges[b], edges[b + 1])
        hist = np.zeros((len(blocks) + 1, int(n_bins.sum())), np.int64)
        period = int(c.refractory_us)
        filter_on = c.cutoff_hz > 0

        def block_pass(b: int) -> int | None:
            blk = blocks[b]
            p0, p1 = blk.p0, blk.p1
            # the buffers grow in place: the same objects throughout
            args = (
                x, log_x, p0, p1, self._log_knee, self._log, self._ref, self._c_on, self._c_off,
                self._leak_slope, self._knee, self._log_slope, filter_on, gains[0], gains[1],
                self._has_leak, leak[0], leak[1], rebase, self._last_us, period, t0, dt_us,
                self._xy, bin_start, keyed, hist[b], blk.cand, blk.d0, blk.d1, blk.xy, blk.off,
                blk.pol, blk.ends,
            )  # fmt: skip
            if pending is not None:
                pending.block(b)  # its buffers' previous contents, before they are reused
            f, j, k, n, status = 0, -1, 0, 0, 0
            with np.errstate(divide="ignore"):  # ln(0) = -inf is replaced below the knee
                while f < n_frames and status != 2:
                    if j < 0:  # frame by frame: the log is read back while in cache
                        np.log(x[f, p0:p1], out=log_x[p0:p1])
                    f, j, k, n, status = kernels.block_events(*args, f, f + 1, j, k, n)
                    if status == 1:
                        blk.grow()  # the pass stopped for room
            return f if status == 2 else None

        noise: list[tuple[np.ndarray, ...]] = []

        def draw_noise() -> None:
            if pending is not None:
                pending.noise()
            if c.shot_noise_rate_hz > 0:
                noise.extend(self._shot_noise(int(t0[f]), int(dt_us[f])) for f in range(n_frames))

        bad = [f for f in self._run_blocks(block_pass, draw_noise, 0) if f is not None]
        self._t_us = int(t_end[-1])
        if pending is not None:
            pending.finish()
        if bad:
            self._started = False
            self._check_values(x[min(bad)], "frame")  # raises ShapeError, naming the values
        self._block_events = [int(blk.ends[n_frames - 1]) for blk in blocks]
        total = sum(self._block_events)
        if noise:
            pix, off, pol = (np.concatenate([part[i] for part in noise]) for i in range(3))
            ends = np.cumsum([len(part[0]) for part in noise])
            kernels.count_bins(off, ends, bin_start, keyed, hist[-1])
            noise = [(self._xy[pix], off, pol, ends)]
            total += len(pix)
        return _Plan(t0, bin_start, keyed, hist, noise, total, n_frames)

    def _writer(self, plan: _Plan, out: tuple[np.ndarray, ...], base: int) -> _Writer:
        """Pass two, as three steps: every block (:attr:`_Writer.block`, concurrently) and the
        shot noise (a last block) write their events of the chunk at their sorted places
        ``out[i][base:base + plan.total]``, then :attr:`_Writer.finish`. The places come
        from the histograms: a stable counting sort by (interval, offset) of the blocks' lists
        one after the other, which is the single-block order (ties in pixel order, then shot
        noise). Intervals of 65.536 ms or more are binned whole, then sorted by numpy's stable
        argsort (the same order)."""
        hist, n_frames = plan.hist, plan.n_frames
        pos = np.empty_like(hist)
        first = np.empty(hist.shape[1] + 1, np.int64)  # the first slot of each bin, the end
        kernels.bin_places(hist, base, pos, first)
        blocks = self._blocks
        args = (plan.bin_start, plan.keyed, plan.t0)

        def block_write(b: int) -> None:
            blk = blocks[b]
            ends = blk.ends[:n_frames]
            kernels.scatter_events(blk.xy, blk.off, blk.pol, ends, *args, pos[b], *out)

        def noise_write() -> None:
            for xy, off, pol, ends in plan.noise:
                kernels.scatter_events(xy, off, pol, ends, *args, pos[-1], *out)

        def finish() -> None:
            for f in np.flatnonzero(~plan.keyed):
                b = plan.bin_start[f]
                lo, hi = first[b], first[b + 1]
                if hi - lo > 1:
                    order = np.argsort(out[2][lo:hi], kind="stable")
                    for a in out:
                        a[lo:hi] = a[lo:hi][order]

        return _Writer(block_write, noise_write, finish)

    def _run_blocks(self, fn, extra, kind: int) -> list:
        """``[fn(b) for b in blocks]`` on the threads (:func:`_concurrently`), after
        ``extra()``. When the threads did not pay (less than :data:`_MIN_SPEEDUP` cores'
        work per second: a busy machine, or too little work), the next :data:`_SOLO_CHUNKS`
        passes of that ``kind`` run on this thread alone, then threads are tried again;
        after each further stall in a row the run alone is twice as long (up to
        :data:`_SOLO_CHUNKS_MAX`), after a pass on threads without one it is reset."""
        solo, run = self._solo, self._solo_run
        threads = 1 if solo[kind] > 0 else self.threads
        results, useless = _concurrently(fn, len(self._blocks), extra, threads)
        if solo[kind] > 0:
            solo[kind] -= 1
        elif len(self._blocks) > 1 and threads > 1:
            if useless:  # alone for a while, each time twice as long in a row
                solo[kind] = run[kind]
                run[kind] = min(2 * run[kind], _SOLO_CHUNKS_MAX)
            else:
                run[kind] = _SOLO_CHUNKS
        return results

    def _write(self, writer: _Writer) -> None:
        """All of pass two (:meth:`_writer`) now."""
        self._run_blocks(writer.block, writer.noise, 1)
        writer.finish()

    def _check_frame(self, frame: np.ndarray, name: str, values: bool = True) -> np.ndarray:
        frame = np.asarray(frame)
        if frame.shape != (self.height, self.width):
            raise ShapeError(
                f"{name} must have shape ({self.height}, {self.width}), got {frame.shape}"
            )
        self._check_values(frame, name, values)
        return frame.astype(np.float32, copy=False)

    @staticmethod
    def _check_values(frames: np.ndarray, name: str, values: bool = True) -> None:
        """dtype and size of ``frames``; with ``values``, also that they lie in [0, 1]."""
        if frames.dtype.kind != "f":
            raise ShapeError(
                f"{name} must be float linear intensity in [0, 1], got dtype {frames.dtype}"
                + (" (divide 8-bit images by 255)" if frames.dtype == np.uint8 else "")
            )
        if frames.size == 0:
            raise ShapeError(f"{name} is empty (shape {frames.shape})")
        if not values:
            return
        low, high = frames.min(), frames.max()
        if not (low >= 0 and high <= 1):  # also false for NaN
            if np.isnan(frames).any():
                raise ShapeError(f"{name} holds NaN values")
            raise ShapeError(f"{name} must lie in [0, 1], got values in [{low}, {high}]")


class _Block:
    """Buffers of one pixel block ``p0..p1`` of a stream on the numba backend: candidate lists
    ``(p1 - p0,)``, the events of a chunk of intervals (``x | y << 16`` uint32, offset int64
    µs, polarity int8; grown by doubling) and each interval's end in them."""

    def __init__(self, p0: int, p1: int) -> None:
        self.p0, self.p1 = p0, p1
        self.d0, self.d1 = (np.empty(p1 - p0, np.float32) for _ in range(2))
        self.cand = np.empty(p1 - p0, np.int64)
        cap = max(4096, (p1 - p0) // 4)
        self.xy, self.off, self.pol = (np.empty(cap, d) for d in (np.uint32, np.int64, np.int8))
        self.ends = np.zeros(_CHUNK_FRAMES, np.int64)

    def grow(self) -> None:
        for a in (self.xy, self.off, self.pol):
            a.resize(2 * a.size, refcheck=False)  # keeps the contents

    def move(self, p0: int, p1: int) -> None:
        """Cover pixels ``p0..p1`` from the next chunk on (the candidate lists are scratch)."""
        self.p0, self.p1 = p0, p1
        if p1 - p0 > self.cand.size:
            n = p1 - p0 + (p1 - p0) // 4
            self.d0, self.d1 = (np.empty(n, np.float32) for _ in range(2))
            self.cand = np.empty(n, np.int64)


@dataclass(frozen=True)
class _Plan:
    """One chunk after :meth:`EventSimulator._chunk_events`: per interval ``(F,)`` its start
    ``t0`` (int64 µs), first histogram bin and whether it is binned by offset; the histograms
    ``(blocks + 1, bins)`` int64 (the last row: shot noise); the noise events
    (``[(xy, off, pol, ends)]`` or ``[]``); the chunk's event count."""

    t0: np.ndarray
    bin_start: np.ndarray
    keyed: np.ndarray
    hist: np.ndarray
    noise: list
    total: int
    n_frames: int


@dataclass(frozen=True)
class _Writer:
    """Pass two of a chunk (:meth:`EventSimulator._writer`): ``block(b)`` writes block ``b``'s
    events, ``noise()`` the shot noise's, ``finish()`` sorts the long intervals after both."""

    block: Callable[[int], None]
    noise: Callable[[], None]
    finish: Callable[[], None]


_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def _forget_pool() -> None:
    """After ``fork`` the child has none of the pool's threads: it makes its own."""
    global _POOL, _POOL_LOCK
    _POOL, _POOL_LOCK = None, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def _concurrently(fn, n: int, extra, threads: int) -> tuple[list, bool]:
    """``[fn(0), ..., fn(n - 1)]``, the blocks taken in turn by this thread and up to
    ``threads - 1`` of the shared worker threads, after ``extra()`` on this thread. Waits for
    the blocks only, not for the workers: one the system has not scheduled yet finds no block
    left and does nothing (on a busy machine this thread then does all the work rather than
    waiting). Raises the first exception of a block, once all blocks are done.

    Returns:
        ``(results, useless)``: ``useless`` when the threads did not pay: the blocks' CPU
        time, summed, was under :data:`_MIN_SPEEDUP` times the wall time (a busy machine,
        where a worker gets no core of its own or is descheduled midway, or blocks too small
        for a hand-off).
    """
    helpers = min(threads, n) - 1
    if helpers <= 0:
        extra()
        return [fn(b) for b in range(n)], False
    results: list = [None] * n
    counter = itertools.count()  # next() is atomic (one C call under the GIL)
    done = [threading.Event() for _ in range(n)]
    errors: list[BaseException] = []
    cpu = [0.0] * n  # per block: the CPU time of its thread on it

    def runner() -> None:
        while (b := next(counter)) < n:
            start = time.thread_time()
            try:
                results[b] = fn(b)
            except BaseException as exc:  # noqa: BLE001 - raised again by the caller
                errors.append(exc)
            finally:
                cpu[b] = time.thread_time() - start
                done[b].set()

    pool = _pool()
    for _ in range(helpers):
        pool.submit(runner)
    start = time.perf_counter()
    try:
        extra()
    finally:
        runner()
        for event in done:
            event.wait()
        wall = time.perf_counter() - start
    if errors:
        raise errors[0]
    return results, sum(cpu) < _MIN_SPEEDUP * wall


def _pool() -> ThreadPoolExecutor:
    """The shared worker threads (``os.cpu_count() - 1``), started on first use and waited
    for once, so that a first pass does not find them still starting."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            workers = max(1, (os.cpu_count() or 1) - 1)
            pool = ThreadPoolExecutor(workers, thread_name_prefix="evstereo-sim")
            barrier = threading.Barrier(workers)
            for f in [pool.submit(barrier.wait) for _ in range(workers)]:
                f.result()  # every worker thread exists and has run
            _POOL = pool
        return _POOL


def _balanced_edges(edges: list[int], events: list[int]) -> list[int]:
    """Block edges (pixel indices, ``B + 1`` increasing, from 0 to ``P``) that share the work
    evenly, from the current ``edges`` and each block's event count in the last chunk: a
    block's work is estimated as its pixels plus :data:`_EVENT_COST` per event, spread evenly
    over its pixels. Inner edges are rounded to 16 pixels (64-byte lines of the float32 state)
    where the blocks are large enough (every block then keeps 16 pixels or more, else one)."""
    n_blocks, n_px = len(events), edges[-1]
    work = np.diff(edges) + _EVENT_COST * np.asarray(events, np.float64)
    cum = np.concatenate([[0.0], np.cumsum(work)])
    inner = np.interp(cum[-1] * np.arange(1, n_blocks) / n_blocks, cum, edges)
    align = 16 if n_px >= 64 * n_blocks else 1
    new = [0, *(int(round(e / align)) * align for e in inner), n_px]
    for b in range(1, n_blocks):  # each block keeps ``align`` pixels or more
        top = (n_px - (n_blocks - b) * align) // align * align
        new[b] = min(max(new[b], new[b - 1] + align), top)
    return new


def _chunks(dt_us: np.ndarray) -> list[tuple[int, int]]:
    """Interval index ranges ``[(i0, i1)]`` covering ``dt_us`` (``(T - 1,)`` int64 µs): at most
    :data:`_CHUNK_FRAMES` intervals and :data:`_CHUNK_BINS` histogram bins each (at least one
    interval)."""
    bins = np.where(dt_us < _KEYED_US, dt_us + 1, 1).tolist()
    out, i0, used = [], 0, 0
    for i, b in enumerate(bins):
        if i > i0 and (i - i0 == _CHUNK_FRAMES or used + b > _CHUNK_BINS):
            out.append((i0, i))
            i0, used = i, 0
        used += b
    if i0 < len(bins):
        out.append((i0, len(bins)))
    return out


def _event_arrays(n: int) -> tuple[np.ndarray, ...]:
    """Empty ``x``, ``y`` (uint16), ``t`` (int64), ``p`` (int8) arrays of length ``n``."""
    return tuple(np.empty(n, d) for d in (np.uint16, np.uint16, np.int64, np.int8))


def _grown(a: np.ndarray, n: int, cap: int) -> np.ndarray:
    """A new array of ``cap`` elements of ``a``'s dtype starting with ``a[:n]``."""
    b = np.empty(cap, a.dtype)
    b[:n] = a[:n]
    return b


def _filter_gains(cutoff_hz: float, dt_s: float) -> tuple[np.float32, np.float32]:
    """``(255 g, 20 g)`` in float32 with ``g = 2 pi f dt / 275``: the low-pass filter's
    ``eps = min(1, 255 g I + 20 g)`` (v2e's intensity-dependent rate)."""
    gain = np.float32(2.0 * math.pi * cutoff_hz * dt_s / 275.0)
    return np.float32(255.0 * gain), np.float32(20.0 * gain)


def _check_times(times_us: np.ndarray, n_frames: int) -> np.ndarray:
    times = np.asarray(times_us)
    if times.shape != (n_frames,):
        raise ShapeError(f"times_us must have shape ({n_frames},), got {times.shape}")
    if times.dtype.kind not in "iu":
        raise EventsError(
            f"times_us must be integer microseconds, got dtype {times.dtype}; from seconds "
            "use np.round(t_s * 1e6).astype(np.int64)"
        )
    times = times.astype(np.int64)
    if n_frames > 1 and np.any(np.diff(times) <= 0):
        bad = int(np.argmax(np.diff(times) <= 0))
        raise EventsError(
            f"times_us must increase strictly: times_us[{bad}]={times[bad]} >= "
            f"times_us[{bad + 1}]={times[bad + 1]}"
        )
    return times
