"""Tests of the event simulator: counts, timing, noise rates, determinism, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.errors import ConfigError, EventsError, ShapeError
from evstereo.events import Events
from evstereo.sim import EventSimulator, SimulatorConfig, lin_log, simulator
from evstereo.sim.presets import PRESETS, preset_config
from evstereo.sim.simulator import BACKENDS

EXACT = SimulatorConfig(threshold_sigma=0.0)  # clean, identical pixels


def _ramp(start: np.ndarray, end: np.ndarray, n: int) -> np.ndarray:
    """(n, H, W) frames going linearly in log intensity from ``start`` to ``end``."""
    w = np.linspace(0.0, 1.0, n)[:, None, None]
    return np.exp(np.log(start)[None] * (1 - w) + np.log(end)[None] * w).astype(np.float32)


def _times(n: int, dt_us: int = 1000) -> np.ndarray:
    return np.arange(n, dtype=np.int64) * dt_us


def _texture(rng: np.random.Generator, n: int, height: int = 12, width: int = 16) -> np.ndarray:
    """A drifting sinusoidal pattern, ``(n, H, W)`` in [0.05, 0.95]."""
    yy, xx = np.mgrid[0:height, 0:width]
    phase = rng.random(3) * 6.28
    frames = [
        0.5
        + 0.45 * np.sin(0.7 * (xx - 0.4 * i) + phase[0]) * np.cos(0.5 * (yy + 0.2 * i) + phase[1])
        for i in range(n)
    ]
    return np.asarray(frames, dtype=np.float32)


def _per_pixel(ev: Events, polarity: int | None = None) -> np.ndarray:
    keep = np.ones(len(ev), bool) if polarity is None else ev.p == polarity
    flat = ev.y[keep].astype(np.int64) * ev.width + ev.x[keep]
    return np.bincount(flat, minlength=ev.height * ev.width).reshape(ev.height, ev.width)


def test_lin_log_is_v2e_lin_log():
    x = np.array([0.0, 5 / 255, 20 / 255, 0.5, 1.0])
    expected = np.where(x * 255 > 20, np.log(np.maximum(x, 1e-9) * 255), x * 255 * np.log(20) / 20)
    np.testing.assert_allclose(lin_log(x), expected, rtol=1e-6, atol=1e-6)


def test_counts_follow_log_change_on_a_ramp(rng):
    start = rng.uniform(0.1, 0.9, (6, 7))
    end = rng.uniform(0.1, 0.9, (6, 7))
    frames = _ramp(start, end, 40)
    ev = EventSimulator(EXACT, 6, 7).simulate(frames, _times(40))
    change = lin_log(frames[-1]) - lin_log(frames[0])
    expected = np.floor(np.abs(change) / 0.2 + 1e-4)
    assert np.abs(_per_pixel(ev) - expected).max() <= 1
    assert np.mean(_per_pixel(ev) == expected) > 0.95
    # each pixel's polarity is the sign of its change
    assert np.all(_per_pixel(ev, -1)[change > 0] == 0)
    assert np.all(_per_pixel(ev, 1)[change < 0] == 0)


def test_polarity_balance_up_then_down(rng):
    low = rng.uniform(0.1, 0.3, (5, 5))
    high = rng.uniform(0.6, 0.9, (5, 5))
    frames = np.concatenate([_ramp(low, high, 20), _ramp(high, low, 20)[1:]])
    times = _times(len(frames))
    ev = EventSimulator(EXACT, 5, 5).simulate(frames, times)
    on, off = _per_pixel(ev, 1), _per_pixel(ev, -1)
    assert on.sum() > 50
    assert np.abs(on - off).max() <= 1
    # with threshold mismatch, balance holds on the whole only (C_on != C_off per pixel)
    ev = EventSimulator.from_preset("clean", 5, 5, seed=3).simulate(frames, times)
    on, off = _per_pixel(ev, 1), _per_pixel(ev, -1)
    assert abs(on.sum() - off.sum()) < 0.1 * on.sum()


def test_interpolated_times_on_a_hand_case():
    i0, i1 = 0.2, 0.9  # one pixel, one interval, several thresholds
    l0, l1 = float(lin_log(np.array(i0))), float(lin_log(np.array(i1)))
    frames = np.array([i0, i1], dtype=np.float32).reshape(2, 1, 1)
    t0, t1 = 10_000, 20_000
    ev = EventSimulator(EXACT, 1, 1).simulate(frames, np.array([t0, t1]))
    n = int(np.floor((l1 - l0) / 0.2))
    assert n == 7 and len(ev) == n
    k = np.arange(1, n + 1)
    expected = t0 + (t1 - t0) * (k * 0.2) / (l1 - l0)
    np.testing.assert_allclose(ev.t, expected, atol=1.0)
    assert np.all(ev.p == 1)
    assert np.all((ev.t >= t0) & (ev.t <= t1))


def test_times_sorted_and_inside_their_interval(rng):
    frames = _texture(rng, 30)
    times = np.cumsum(rng.integers(200, 3000, 30)).astype(np.int64)
    for name in PRESETS:
        ev = EventSimulator.from_preset(name, 12, 16, seed=1).simulate(frames, times)
        assert len(ev) > 100
        assert np.all(np.diff(ev.t) >= 0)
        assert ev.t.min() >= times[0] and ev.t.max() <= times[-1]


def test_refractory_period_holds(rng):
    fast = _texture(rng, 60) * 0.9 + 0.05
    times = _times(60, dt_us=300)  # fast motion: pixels fire often
    config = SimulatorConfig(threshold_sigma=0.0, threshold_on=0.05, threshold_off=0.05)

    def min_gap(ev: Events) -> int:
        order = np.lexsort((ev.t, ev.y, ev.x))
        x, y, t = ev.x[order], ev.y[order], ev.t[order]
        same = (x[1:] == x[:-1]) & (y[1:] == y[:-1])
        return int(np.diff(t)[same].min())

    free = EventSimulator(config, 12, 16).simulate(fast, times)
    assert min_gap(free) < 500  # without the period, events come closer than 500 us
    held = EventSimulator(
        SimulatorConfig(
            threshold_sigma=0.0, threshold_on=0.05, threshold_off=0.05, refractory_us=500
        ),
        12,
        16,
    ).simulate(fast, times)
    assert 0 < len(held) < len(free)
    assert min_gap(held) >= 500


def test_same_seed_same_bytes_and_seeds_differ(rng):
    frames = _texture(rng, 25)
    times = _times(25)
    a = EventSimulator.from_preset("noisy", 12, 16, seed=7).simulate(frames, times)
    b = EventSimulator.from_preset("noisy", 12, 16, seed=7).simulate(frames, times)
    assert a.to_structured().tobytes() == b.to_structured().tobytes()
    sim = EventSimulator.from_preset("clean", 12, 16, seed=7)
    assert sim.simulate(frames, times).equals(sim.simulate(frames, times))  # reset restarts
    c = EventSimulator.from_preset("clean", 12, 16, seed=8).simulate(frames, times)
    assert not c.equals(sim.simulate(frames, times))
    on_7, _ = sim.thresholds
    on_8, _ = EventSimulator.from_preset("clean", 12, 16, seed=8).thresholds
    assert abs(on_7.std() - 0.02) < 0.01 and not np.array_equal(on_7, on_8)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_streaming_equals_batch(rng, name):
    frames = _texture(rng, 20)
    times = _times(20, dt_us=700)
    batch = EventSimulator.from_preset(name, 12, 16, seed=2).simulate(frames, times)
    sim = EventSimulator.from_preset(name, 12, 16, seed=2)
    sim.reset(frames[0].astype(np.float64), int(times[0]))
    parts = [sim.step(frames[i], int(times[i])) for i in range(1, 20)]
    assert Events.concatenate(parts).equals(batch)


def test_fast_path_equals_general_path(rng):
    frames = _texture(rng, 30)
    times = _times(30)
    fast = EventSimulator.from_preset("clean", 12, 16, seed=4, backend="numpy")
    general = EventSimulator.from_preset("clean", 12, 16, seed=4, backend="numpy")
    general._bounded = False
    assert fast._bounded
    assert fast.simulate(frames, times).equals(general.simulate(frames, times))


def _structured_bytes(ev: Events) -> bytes:
    return ev.to_structured().tobytes()


def _hard_sequence(rng: np.random.Generator, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Frames with everything that stresses the two backends' agreement: pixels below the
    log knee and at 0, fast changes (several events per pixel and interval), a static region
    (leak), uneven frame intervals, up and down."""
    frames = _texture(rng, n, 14, 18)
    frames[:, :3, :4] *= 0.1  # dark, below the knee
    frames[::3, :2, :2] = 0.0
    frames[:, -3:, -5:] = 0.6  # static
    frames[n // 2 :: 4, 5:8, 6:10] = 0.95  # flashes: several thresholds in one interval
    times = np.cumsum(rng.integers(150, 2500, n)).astype(np.int64)
    return frames, times


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_backends_give_identical_bytes(rng, name):
    frames, times = _hard_sequence(rng)
    overrides = {"refractory_us": 300} if name == "clean" else {}
    ev = {
        b: EventSimulator.from_preset(name, 14, 18, seed=9, backend=b, **overrides).simulate(
            frames, times
        )
        for b in BACKENDS
    }
    assert len(ev["numpy"]) > 200
    assert np.any(ev["numpy"].p == -1) and np.any(ev["numpy"].p == 1)
    assert _structured_bytes(ev["numba"]) == _structured_bytes(ev["numpy"])


STRONG = SimulatorConfig(
    threshold_sigma=0.06,
    refractory_us=700,
    leak_rate_hz=3.0,
    shot_noise_rate_hz=20.0,
    cutoff_hz=80.0,
)
"""Mismatch, refractory, leak (with rebasing of the drift), shot noise and filter all on and
strong."""


def test_backends_identical_with_every_effect_strong(rng):
    """:data:`STRONG`, streamed with long intervals (over 65 ms: the argsort path of the
    sort)."""
    config = STRONG
    frames, _ = _hard_sequence(rng, 30)
    times = np.cumsum(rng.integers(2_000, 90_000, 30)).astype(np.int64)
    sims = {b: EventSimulator(config, 14, 18, seed=11, backend=b) for b in BACKENDS}
    for sim in sims.values():
        sim.reset(frames[0], int(times[0]))
    total = 0
    for i in range(1, 30):
        parts = {b: sim.step(frames[i], int(times[i])) for b, sim in sims.items()}
        assert _structured_bytes(parts["numba"]) == _structured_bytes(parts["numpy"]), i
        total += len(parts["numpy"])
    assert total > 300


@pytest.mark.parametrize("run_length", [1, 4, 64])
def test_batch_in_runs_of_frames_equals_numpy(rng, monkeypatch, run_length):
    """The numba batch path hands the kernel ``run_length`` frames per call: the filter,
    leak clock, shot noise and refractory state carry over from one call to the next, long
    and short intervals mixed (both sorts)."""
    monkeypatch.setattr(simulator, "_run_length", lambda n_px, blocks: run_length)
    frames, _ = _hard_sequence(rng, 30)
    steps = rng.integers(150, 2_500, 30)
    steps[::5] = rng.integers(70_000, 90_000, 6)
    times = np.cumsum(steps).astype(np.int64)
    ev = {b: EventSimulator(STRONG, 14, 18, seed=5, backend=b).simulate(frames, times)
          for b in BACKENDS}  # fmt: skip
    assert len(ev["numpy"]) > 300
    assert _structured_bytes(ev["numba"]) == _structured_bytes(ev["numpy"])


def test_backends_identical_when_buffers_grow():
    """A first interval with far more events than the initial buffers hold (every pixel
    crosses many thresholds)."""
    frames = np.empty((3, 40, 50), np.float32)
    frames[0], frames[1], frames[2] = 0.001, 1.0, 0.02
    config = SimulatorConfig(threshold_sigma=0.01, threshold_on=0.05, threshold_off=0.05)
    ev = {
        b: EventSimulator(config, 40, 50, backend=b).simulate(frames, _times(3)) for b in BACKENDS
    }
    assert len(ev["numpy"]) > 40 * 50 * 20
    assert _structured_bytes(ev["numba"]) == _structured_bytes(ev["numpy"])


def test_off_events_are_interpolated_in_time():
    """A falling pixel's events spread over the interval like a rising one's (they used to be
    stamped at the interval's start)."""
    for backend in BACKENDS:
        up = EventSimulator(EXACT, 1, 1, backend=backend).simulate(
            np.array([0.2, 0.9], np.float32).reshape(2, 1, 1), np.array([0, 10_000])
        )
        down = EventSimulator(EXACT, 1, 1, backend=backend).simulate(
            np.array([0.9, 0.2], np.float32).reshape(2, 1, 1), np.array([0, 10_000])
        )
        assert len(down) == len(up) == 7 and np.all(down.p == -1)
        np.testing.assert_allclose(down.t, up.t, atol=2)  # k thresholds from the start
        assert np.all(np.diff(down.t) > 1000)


def test_unknown_backend():
    with pytest.raises(ConfigError, match=r"known backends: \['numba', 'numpy'\]"):
        EventSimulator.from_preset("clean", 4, 4, backend="cuda")


def test_shot_noise_rate():
    rate_hz, height, width, seconds = 40.0, 10, 20, 1.0
    config = SimulatorConfig(threshold_sigma=0.0, shot_noise_rate_hz=rate_hz)
    frames = np.full((101, height, width), 0.5, dtype=np.float32)
    ev = EventSimulator(config, height, width, seed=5).simulate(frames, _times(101, 10_000))
    expected = rate_hz * height * width * seconds
    assert abs(len(ev) - expected) < 5 * np.sqrt(expected)
    assert abs(np.mean(ev.p == 1) - 0.5) < 0.05
    assert np.all(np.diff(ev.t) >= 0)


def test_leak_rate():
    rate_hz, height, width = 5.0, 8, 10
    config = SimulatorConfig(threshold_sigma=0.0, leak_rate_hz=rate_hz)
    frames = np.full((201, height, width), 0.4, dtype=np.float32)
    ev = EventSimulator(config, height, width, seed=6).simulate(frames, _times(201, 10_000))
    expected = rate_hz * height * width * 2.0
    assert abs(len(ev) - expected) < 0.1 * expected
    assert np.all(ev.p == 1)  # leak moves the reference down: ON events


def test_low_pass_slows_dark_pixels():
    config = SimulatorConfig(threshold_sigma=0.0, cutoff_hz=50.0)
    step = np.empty((41, 1, 2), dtype=np.float32)
    step[0] = [[0.1, 0.2]]
    step[1:] = [[0.4, 0.8]]  # the same log step (x4), darker and brighter
    ev = EventSimulator(config, 1, 2).simulate(step, _times(41))
    unfiltered = EventSimulator(EXACT, 1, 2).simulate(step, _times(41))
    assert len(unfiltered) == 12 and np.all(unfiltered.t <= 1000)  # all in the first interval
    dark, bright = ev.t[ev.x == 0], ev.t[ev.x == 1]
    assert len(bright) == 6 and dark.size > 0  # the filter delays the events
    assert dark.mean() > bright.mean() > 1000


def test_unknown_preset_lists_known():
    with pytest.raises(ConfigError, match="clean"):
        EventSimulator.from_preset("bright", 4, 4)
    with pytest.raises(ConfigError, match="threshold_on"):
        preset_config("clean", threshold_on=-0.1)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_inputs(backend):
    sim = EventSimulator.from_preset("clean", 3, 4, backend=backend)
    good = np.full((3, 3, 4), 0.5, dtype=np.float32)
    with pytest.raises(ShapeError, match=r"\(T, 3, 4\)"):
        sim.simulate(good[:, :, :3], _times(3))
    with pytest.raises(ShapeError, match=r"shape \(3,\)"):
        sim.simulate(good, _times(4))
    with pytest.raises(EventsError, match="increase strictly"):
        sim.simulate(good, np.array([0, 5, 5]))
    with pytest.raises(EventsError, match="integer microseconds"):
        sim.simulate(good, np.array([0.0, 1.0, 2.0]))
    nan = good.copy()
    nan[1, 0, 0] = np.nan
    with pytest.raises(ShapeError, match="NaN"):
        sim.simulate(nan, _times(3))
    with pytest.raises(ShapeError, match=r"\[0, 1\]"):
        sim.simulate(good * 3, _times(3))
    with pytest.raises(ShapeError, match="divide 8-bit"):
        sim.simulate(good.astype(np.uint8), _times(3))
    fresh = EventSimulator.from_preset("clean", 3, 4, backend=backend)
    with pytest.raises(EventsError, match="reset"):
        fresh.step(good[0], 10)
    fresh.reset(good[0], 10)
    with pytest.raises(EventsError, match="increase"):
        fresh.step(good[1], 10)
    with pytest.raises(ShapeError, match=r"\(3, 4\)"):
        fresh.step(good[1, :2], 20)
    with pytest.raises(ShapeError, match=r"frame must lie in \[0, 1\], got values in \[0.5, 3"):
        fresh.step(good[1] * np.array([1, 1, 1, 6], np.float32), 20)
    fresh.reset(good[0], 10)  # a rejected frame may have moved the state: reset restarts
    assert len(fresh.step(good[1], 20)) == 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_advance_equals_steps_and_splits_a_batch(rng, backend):
    """``advance`` over several frames gives the bytes of ``step`` on each, and ``simulate``
    split into a reset and several advances gives the bytes of the whole batch."""
    frames, times = _hard_sequence(rng, 24)
    whole = EventSimulator(STRONG, 14, 18, seed=2, backend=backend).simulate(frames, times)
    stepped = EventSimulator(STRONG, 14, 18, seed=2, backend=backend)
    stepped.reset(frames[0], int(times[0]))
    steps = [stepped.step(frames[i], int(times[i])) for i in range(1, 24)]
    advanced = EventSimulator(STRONG, 14, 18, seed=2, backend=backend)
    advanced.reset(frames[0], int(times[0]))
    parts = [advanced.advance(frames[a:b], times[a:b]) for a, b in ((1, 2), (2, 11), (11, 24))]
    assert len(whole) > 300
    assert _structured_bytes(Events.concatenate(parts)) == _structured_bytes(whole)
    assert _structured_bytes(Events.concatenate(steps)) == _structured_bytes(whole)
    with pytest.raises(ShapeError, match="empty"):
        advanced.advance(frames[:0], times[:0])


def test_advance_errors():
    sim = EventSimulator.from_preset("clean", 3, 4)
    frames = np.full((2, 3, 4), 0.5, np.float32)
    with pytest.raises(EventsError, match=r"reset\(first_frame, t_us\) before advance"):
        sim.advance(frames, np.array([10, 20]))
    sim.reset(frames[0], 10)
    with pytest.raises(EventsError, match="times_us\\[0\\]=10 after 10"):
        sim.advance(frames, np.array([10, 20]))
    with pytest.raises(ShapeError, match=r"\(T, 3, 4\)"):
        sim.advance(frames[:, :2], np.array([20, 30]))
    with pytest.raises(EventsError, match="increase strictly"):
        sim.advance(frames, np.array([30, 20]))
