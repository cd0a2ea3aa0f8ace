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
rounds), never over pixels.
"""

from __future__ import annotations

import math

import numpy as np

from evstereo.errors import ConfigError, EventsError, ShapeError
from evstereo.events.container import Events, _trusted
from evstereo.sim import kernels, threaded
from evstereo.sim.presets import SimulatorConfig, preset_config

BACKENDS = ("numba", "numpy")
"""Implementations of :class:`EventSimulator`: ``numba`` (compiled kernels, the default) and
``numpy`` (the vectorised reference); the same seed gives the same bytes with either."""

_NEVER_US = np.iinfo(np.int64).min // 4

MAX_INTERVAL_US = (1 << 32) - 1
"""The longest interval between two frames, µs (the kernels keep an event's time inside its
interval as a 32-bit offset)."""
_REBASE_LEAK_S = 1.0
_WIDEN = 4e-6  # relative widening of the intensity bounds, well above float32 rounding
_TINY = np.float32(1e-12)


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
        threads: threads of the numba backend (pixel blocks, see
            :mod:`evstereo.sim.threaded`); ``None``: every core this process may use. Calls
            with little work (under :data:`threaded.MIN_WORK` pixel-frames, e.g. one
            :meth:`step` of a small sensor) stay on one thread. The events are the same bytes
            whatever the count.

    Raises:
        ShapeError: sensor size outside 1..65535.
        ConfigError: unknown backend, or ``threads`` below 1.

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
        if int(height) <= 0 or int(width) <= 0 or height > 65535 or width > 65535:
            raise ShapeError(f"sensor size must be in 1..65535, got {height}x{width}")
        if backend not in BACKENDS:
            raise ConfigError(
                f"unknown simulator backend {backend!r}; known backends: {list(BACKENDS)}"
            )
        if threads is not None and (
            isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1
        ):
            raise ConfigError(f"threads must be a positive count or None, got {threads!r}")
        self.config = config
        self.backend = backend
        self.threads = threaded.available_cores() if threads is None else int(threads)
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
        self._scratch: _Scratch | None = None
        self._blocks: threaded.BlockScratch | None = None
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
            ConfigError: unknown preset, override or backend, or bad ``threads``.
        """
        return cls(
            preset_config(name, **overrides), height, width, seed, backend=backend, threads=threads
        )

    @property
    def thresholds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-pixel ``(C_on, C_off)``, each float32 ``(H, W)`` (copies)."""
        shape = (self.height, self.width)
        return self._c_on.reshape(shape).copy(), self._c_off.reshape(shape).copy()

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
        if self.backend == "numba" and self._scratch is None:  # kept across resets
            self._scratch = _Scratch(x.size)
            blocks = min(self.threads * threaded.BLOCKS_PER_THREAD, x.size // 16)
            blocks = max(min(blocks, x.size // threaded.MIN_BLOCK_PX), min(self.threads, blocks))
            use = self.threads > 1 and blocks > 1
            self._blocks = threaded.BlockScratch(x.size, blocks) if use else None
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
        self._check_next_time(int(t_us), "t_us")
        return self._step(frame.reshape(-1), int(t_us))

    # --- batch -------------------------------------------------------------------------

    def simulate(self, frames: np.ndarray, times_us: np.ndarray) -> Events:
        """Events of a whole sequence: :meth:`reset` on the first frame, :meth:`advance` over
        the rest (so the output equals the streaming form's, byte for byte).

        Args:
            frames: ``(T, H, W)`` float, linear intensity in [0, 1].
            times_us: ``(T,)`` integer microseconds, strictly increasing.

        Returns:
            Events sorted by time on the ``H`` x ``W`` sensor.

        Raises:
            ShapeError: shapes disagree, wrong dtype, NaN, or values outside [0, 1].
            EventsError: times not integers, not strictly increasing, or more than
                :data:`MAX_INTERVAL_US` apart.
        """
        frames, times = self._checked_batch(frames, times_us)
        self.reset(frames[0], int(times[0]))
        return self._advance(frames[1:], times)

    def advance(self, frames: np.ndarray, times_us: np.ndarray) -> Events:
        """Advance the stream over several frames at once: the events of :meth:`step` on each
        in turn, byte for byte, with less overhead per frame (and, on the numba backend, the
        frames of a run processed by several threads).

        Args:
            frames: ``(T, H, W)`` float, linear intensity in [0, 1].
            times_us: ``(T,)`` integer microseconds, strictly increasing, after the stream's
                present time.

        Returns:
            the events in ``(t_prev, times_us[-1]]``, sorted by time.

        Raises:
            EventsError: :meth:`reset` was not called, or bad times (as in :meth:`simulate`).
            ShapeError: as in :meth:`simulate`.
        """
        if not self._started:
            raise EventsError("call reset(first_frame, t_us) before advance(frames, times_us)")
        frames, times = self._checked_batch(frames, times_us)
        self._check_next_time(int(times[0]), "times_us[0]")
        return self._advance(frames, np.concatenate([[self._t_us], times]).astype(np.int64))

    def _check_next_time(self, t_us: int, name: str) -> None:
        """The stream's next frame time ``t_us`` (called ``name`` in the message) must follow
        its present time, at most :data:`MAX_INTERVAL_US` later."""
        if t_us <= self._t_us:
            raise EventsError(f"frame times must increase: got {name}={t_us} after {self._t_us}")
        if t_us - self._t_us > MAX_INTERVAL_US:
            raise EventsError(_long_interval(self._t_us, t_us))

    def _checked_batch(self, frames: np.ndarray, times_us: np.ndarray) -> tuple[np.ndarray, ...]:
        frames = np.asarray(frames)
        if frames.ndim != 3 or frames.shape[1:] != (self.height, self.width):
            raise ShapeError(
                f"frames must have shape (T, {self.height}, {self.width}), got {frames.shape}"
            )
        times = _check_times(times_us, len(frames))
        self._check_values(frames, "frames", values=self.backend == "numpy")  # numba: per frame
        if self.backend == "numba":  # converted run by run into a reused buffer (_advance_numba)
            return frames, times
        return frames.astype(np.float32, copy=False), times

    def _advance(self, frames: np.ndarray, times: np.ndarray) -> Events:
        """The events of ``frames`` (``(N, H, W)`` float, checked; float32 on the numpy backend,
        any float on the numba one, converted run by run) ending the intervals of
        ``times`` (``(N + 1,)`` int64 µs, ``times[0]`` the stream's time)."""
        if len(frames) == 0:
            return self._empty
        if self.backend == "numba":
            return self._advance_numba(frames, times)
        parts = [
            self._step(frame.reshape(-1), int(t))
            for frame, t in zip(frames, times[1:], strict=True)
        ]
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
        times = np.array([self._t_us, t_us], np.int64)
        x = np.ascontiguousarray(x, dtype=np.float32).reshape(1, -1)
        out, total = self._run_numba(x, times, _event_arrays(0), 0, lambda needed, *_: needed)
        if total == 0:
            return self._empty
        return _trusted(*out, self.height, self.width)

    def _advance_numba(self, frames: np.ndarray, times: np.ndarray) -> Events:
        """:meth:`_advance` in runs of :func:`_run_length` frames, each interval sorted
        straight into the output arrays. They are allocated at twice the count extrapolated
        from the events so far (four times while fewer than 16 intervals are in, which a
        regrowth's copy would cost more; untouched capacity costs only address space, and large
        arrays get huge pages), regrown when full, and shrunk in place at the end
        (``ndarray.resize``: no copy)."""
        n_frames, n_px = len(frames), self.height * self.width
        out, total = _event_arrays(0), 0
        run = _run_length(n_px, self._blocks is not None)
        for start in range(0, n_frames, run):
            stop = min(start + run, n_frames)

            def capacity(needed: int, frame: int, size: int, start: int = start) -> int:
                done = start + frame + 1  # intervals once this frame's is in
                margin = 4 if done < 16 else 2  # few intervals: a rougher extrapolation
                return max(2 * size, margin * needed * n_frames // done, 1 << 16)

            out, total = self._run_numba(
                self._float32_run(frames[start:stop]), times[start : stop + 1], out, total, capacity
            )
        if total == 0:
            return self._empty
        for a in out:
            a.resize(total, refcheck=False)  # owned, unshared arrays
        return _trusted(*out, self.height, self.width)

    def _float32_run(self, frames: np.ndarray) -> np.ndarray:
        """``(T, H, W)`` float frames as ``(T, P)`` contiguous float32: a view when they are
        already, else copied into a reused scratch buffer (a float64 sequence converted whole
        would cost a fresh allocation as large as the input, and its page faults)."""
        if frames.dtype == np.float32 and frames.flags.c_contiguous:
            return frames.reshape(len(frames), -1)
        buffer = self._scratch.frames(len(frames))
        np.copyto(buffer.reshape(frames.shape), frames, casting="same_kind")
        return buffer

    def _run_numba(
        self,
        x: np.ndarray,
        times: np.ndarray,
        out: tuple[np.ndarray, ...],
        total: int,
        capacity,
    ) -> tuple[tuple[np.ndarray, ...], int]:
        """Advance the stream over the frames ``x`` (``(T, P)`` float32) ending the intervals
        of ``times`` (``(T + 1,)`` int64 µs, ``times[0]`` the stream's time), appending their
        events to ``out`` after its first ``total``; ``out`` is regrown to
        ``capacity(needed, frame, size)`` elements when full (``frame``: index in ``x``,
        ``size``: the present length). Returns ``(out, total)``."""
        if self._blocks is not None and x.size >= threaded.MIN_WORK:
            return threaded.run(self, x, times, out, total, capacity)
        s, c = self._scratch, self.config
        n_frames = len(x)
        logs = s.logs(n_frames)
        with np.errstate(divide="ignore"):  # ln(0) = -inf is replaced below the knee
            np.log(x, out=logs)
        gain255, gain20, leak_old, leak_new, rebase = self._interval_params(times)
        noise = self._noise_events(times)
        resume = (0, 0, 0, 0, 0)
        while True:
            status, *resume, total = kernels.run_frames(
                x, logs, times, *resume, total, c.cutoff_hz > 0, gain255, gain20, self._has_leak,
                leak_old, leak_new, rebase, self._log_knee,
                self._knee, self._log_slope, self._log, self._ref, self._c_on, self._c_off,
                self._leak_slope, self._last_us, int(c.refractory_us), self._xy, s.d0s, s.d1s,
                s.crossing, s.xy, s.off, s.pol, s.counts, s.perm, *noise, *out,
            )  # fmt: skip
            if status == kernels.DONE:
                break
            if status == kernels.NEED_SCRATCH:
                s.reserve(2 * s.xy.size)
            elif status == kernels.NEED_OUT:
                frame, pending = resume[0], resume[4]
                cap = capacity(total + pending, frame, out[0].size)
                out = tuple(threaded.grown(a, total, cap) for a in out)
            else:
                self._spoilt_by(x[resume[0]])
        self._t_us = int(times[-1])
        return out, total

    def _spoilt_by(self, frame: np.ndarray) -> None:
        """A kernel found values outside [0, 1] in ``frame``: the state moved already, so the
        stream must be reset; raises the ShapeError that names the values."""
        self._started = False
        self._check_values(frame, "frame")
        raise AssertionError("unreachable: the kernel found values outside [0, 1]")

    def _interval_params(self, times: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per interval of ``times``: the filter gains ``(gain255, gain20)`` and the leak times
        ``(leak_old, leak_new, rebase)`` of :func:`kernels.frame_events` (float32 seconds since
        the last rebase of the references); advances the stream's leak clock."""
        c, n = self.config, len(times) - 1
        gain255, gain20, leak_old, leak_new = (np.zeros(n, np.float32) for _ in range(4))
        rebase = np.zeros(n, np.bool_)
        if c.cutoff_hz <= 0 and not self._has_leak:
            return gain255, gain20, leak_old, leak_new, rebase
        for i, dt_us in enumerate(np.diff(times).tolist()):
            dt_s = dt_us * 1e-6
            if c.cutoff_hz > 0:
                gain255[i], gain20[i] = _filter_gains(c.cutoff_hz, dt_s)
            leak_old[i] = self._leak_s
            if self._has_leak:
                self._leak_s += dt_s
                rebase[i] = self._leak_s > _REBASE_LEAK_S
            leak_new[i] = self._leak_s
            if rebase[i]:
                self._leak_s = 0.0
        return gain255, gain20, leak_old, leak_new, rebase

    def _noise_events(self, times: np.ndarray) -> tuple[np.ndarray, ...]:
        """Shot noise of each interval of ``times``, drawn in order: ``(start, xy, off, pol)``
        with interval ``i``'s events at ``start[i]:start[i + 1]`` (the layout of
        :func:`kernels.run_frames`)."""
        start = np.zeros(len(times), np.int64)
        if self.config.shot_noise_rate_hz <= 0:
            return start, self._xy[:0], np.zeros(0, np.uint32), np.zeros(0, np.int8)
        parts = [
            self._shot_noise(int(t0), int(t1 - t0))
            for t0, t1 in zip(times[:-1], times[1:], strict=True)
        ]
        start[1:] = np.cumsum([len(p[0]) for p in parts])
        pix, off, pol = (np.concatenate([p[i] for p in parts]) for i in range(3))
        return start, self._xy[pix], off.astype(np.uint32), pol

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


class _Scratch:
    """Buffers of one stream on the numba backend: the chunk buffers of the pixel pass, the
    logs of a run of frames, and the unsorted events of an interval (``x | y << 16`` uint32,
    offset uint32 µs, polarity int8), grown by doubling. Unsigned indices and offsets spare
    the kernels numba's negative-index checks."""

    def __init__(self, n_px: int) -> None:
        self.n_px = n_px
        self._logs = np.empty((0, n_px), np.float32)
        self._frames = np.empty((0, n_px), np.float32)
        self.d0s, self.d1s = (np.empty(kernels.CHUNK, np.float32) for _ in range(2))
        self.crossing = np.zeros(kernels.CHUNK, np.uint8)
        cap = max(4096, n_px // 4)
        self.xy, self.off = np.empty(cap, np.uint32), np.empty(cap, np.uint32)
        self.pol, self.perm = np.empty(cap, np.int8), np.empty(cap, np.uint32)
        self.counts = np.empty((1 << 16) + 2, np.int64)

    def frames(self, n_frames: int) -> np.ndarray:
        """A ``(n_frames, P)`` float32 buffer for a run of frames converted to float32."""
        if len(self._frames) < n_frames:
            self._frames = np.empty((n_frames, self.n_px), np.float32)
        return self._frames[:n_frames]

    def logs(self, n_frames: int) -> np.ndarray:
        """A ``(n_frames, P)`` float32 buffer for the frames' logs."""
        if len(self._logs) < n_frames:
            self._logs = np.empty((n_frames, self.n_px), np.float32)
        return self._logs[:n_frames]

    def reserve(self, n: int) -> None:
        if n > self.xy.size:
            cap = max(n, 2 * self.xy.size)
            for a in (self.xy, self.off, self.pol, self.perm):
                a.resize(cap, refcheck=False)


def _run_length(n_px: int, blocks: bool) -> int:
    """Frames per :func:`kernels.run_frames` call, about 4 MB of logs, or per
    :func:`threaded.run` call, about 8 MB (fewer thread hand-offs); 1 to 64 frames."""
    pixel_frames = threaded.RUN_PIXEL_FRAMES if blocks else 1 << 20
    return int(np.clip(pixel_frames // n_px, 1, 64))


def _event_arrays(n: int) -> tuple[np.ndarray, ...]:
    """Empty ``x``, ``y`` (uint16), ``t`` (int64), ``p`` (int8) arrays of length ``n``."""
    return tuple(np.empty(n, d) for d in (np.uint16, np.uint16, np.int64, np.int8))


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
    if n_frames > 1 and np.any(np.diff(times) > MAX_INTERVAL_US):
        bad = int(np.argmax(np.diff(times) > MAX_INTERVAL_US))
        raise EventsError(_long_interval(int(times[bad]), int(times[bad + 1])))
    return times


def _long_interval(t0: int, t1: int) -> str:
    return (
        f"frames {t1 - t0} us apart (at {t0} and {t1} us): intervals must be at most "
        f"{MAX_INTERVAL_US} us (71 minutes; event offsets inside an interval are 32-bit)"
    )
