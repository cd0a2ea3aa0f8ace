"""The numba backend on several threads: the same bytes as one thread and as numpy, in every
path (growth, resume, streaming, long intervals, bad values, a forked child), and the pieces
(block edges, the work sharing)."""

from __future__ import annotations

import multiprocessing
import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, EventsError, ShapeError
from evstereo.sim import EventSimulator, SimulatorConfig, threaded
from evstereo.sim.presets import PRESETS
from tests.sim.test_simulator import STRONG, _hard_sequence, _structured_bytes


@pytest.fixture
def always_threaded(monkeypatch):
    """Every call takes the threaded path, however small, on many blocks and small sort
    items."""
    monkeypatch.setattr(threaded, "MIN_WORK", 0)
    monkeypatch.setattr(threaded, "MIN_BLOCK_PX", 16)
    monkeypatch.setattr(threaded, "SORT_ITEM_EVENTS", 64)


def _events(config, frames, times, threads, backend="numba", seed=9):
    height, width = frames.shape[1:]
    sim = EventSimulator(config, height, width, seed=seed, backend=backend, threads=threads)
    return sim.simulate(frames, times)


@pytest.mark.parametrize("name", sorted(PRESETS))
@pytest.mark.parametrize("threads", [2, 3])
def test_threads_give_the_bytes_of_one_thread_and_numpy(rng, always_threaded, name, threads):
    frames, times = _hard_sequence(rng)
    config = PRESETS[name]
    one = _events(config, frames, times, 1)
    many = _events(config, frames, times, threads)
    reference = _events(config, frames, times, 1, backend="numpy")
    assert len(one) > 200
    assert _structured_bytes(many) == _structured_bytes(one) == _structured_bytes(reference)


def test_threads_with_every_effect_and_long_intervals(rng, always_threaded, monkeypatch):
    """:data:`STRONG` (filter, leak with rebasing, shot noise on the last block, refractory)
    in runs of 4 frames, intervals over 65 ms mixed in (the comparison sort)."""
    from evstereo.sim import simulator

    monkeypatch.setattr(simulator, "_run_length", lambda n_px, blocks: 4)
    frames, _ = _hard_sequence(rng, 30)
    steps = rng.integers(150, 2_500, 30)
    steps[::5] = rng.integers(70_000, 90_000, 6)
    times = np.cumsum(steps).astype(np.int64)
    one = _events(STRONG, frames, times, 1, seed=5)
    many = _events(STRONG, frames, times, 2, seed=5)
    assert len(one) > 300
    assert _structured_bytes(many) == _structured_bytes(one)


def test_threads_when_block_scratch_grows(always_threaded):
    """Far more events in one interval than a block's stretch holds: the blocks stop, the
    scratch doubles (keeping what they wrote) and they resume mid-chunk."""
    frames = np.empty((4, 40, 50), np.float32)
    frames[0], frames[1], frames[2], frames[3] = 0.001, 1.0, 0.02, 0.7
    config = SimulatorConfig(threshold_sigma=0.01, threshold_on=0.05, threshold_off=0.05)
    sim = EventSimulator(config, 40, 50, threads=2)
    sim.reset(frames[0], 0)
    cap0 = sim._blocks.cap
    many = sim.simulate(frames, np.arange(4) * 1000)
    assert sim._blocks.cap > cap0
    one = _events(config, frames, np.arange(4) * 1000, 1, seed=0)
    assert len(one) > 40 * 50 * 40
    assert _structured_bytes(many) == _structured_bytes(one)


def test_threaded_stream_equals_one_thread(rng, always_threaded):
    frames, times = _hard_sequence(rng, 20)
    sims = [EventSimulator(STRONG, 14, 18, seed=3, threads=t) for t in (1, 2)]
    for sim in sims:
        sim.reset(frames[0], int(times[0]))
    for i in range(1, 20):
        parts = [sim.step(frames[i], int(times[i])) for sim in sims]
        assert _structured_bytes(parts[0]) == _structured_bytes(parts[1]), i


def test_threaded_bad_values_raise_and_spoil_the_stream(rng, always_threaded):
    frames, times = _hard_sequence(rng, 10)
    frames[6, 4, 7] = np.nan
    sim = EventSimulator.from_preset("clean", 14, 18, threads=2)
    with pytest.raises(ShapeError, match="NaN"):
        sim.simulate(frames, times)
    with pytest.raises(EventsError, match="reset"):
        sim.step(frames[7], int(times[7]) + 10**6)
    frames[6, 4, 7] = 0.5
    assert len(sim.simulate(frames, times)) > 0  # a reset starts it again


@pytest.mark.parametrize("threads", [0, -2, True, 1.5])
def test_bad_thread_counts(threads):
    with pytest.raises(ConfigError, match="threads must be a positive count"):
        EventSimulator.from_preset("clean", 4, 4, threads=threads)


def test_small_sensors_get_fewer_blocks():
    sim = EventSimulator.from_preset("clean", 128, 160, threads=2)
    sim.reset(np.full((128, 160), 0.5, np.float32), 0)
    assert sim._blocks.n_blocks == 128 * 160 // threaded.MIN_BLOCK_PX
    sim = EventSimulator.from_preset("clean", 260, 346, threads=2)
    sim.reset(np.full((260, 346), 0.5, np.float32), 0)
    assert sim._blocks.n_blocks == 2 * threaded.BLOCKS_PER_THREAD
    assert EventSimulator.from_preset("clean", 260, 346, threads=1)._blocks is None


def test_default_threads_are_the_usable_cores():
    assert EventSimulator.from_preset("clean", 4, 4).threads == threaded.available_cores() >= 1


def test_small_calls_stay_on_one_thread(rng):
    """Under MIN_WORK pixel-frames the serial kernels run (no thread hand-off)."""
    sim = EventSimulator.from_preset("clean", 14, 18, threads=2)
    called = []
    original = threaded.run
    try:
        threaded.run = lambda *a: called.append(1) or original(*a)
        frames, times = _hard_sequence(rng, 5)
        sim.simulate(frames, times)
    finally:
        threaded.run = original
    assert called == []


def _child(queue, frames, times):
    try:
        ev = _events(PRESETS["clean"], frames, times, 2)
        queue.put(_structured_bytes(ev))
    except BaseException as exc:  # pragma: no cover - reported to the parent
        queue.put(repr(exc))


def test_forked_child_runs_its_own_threads(rng, always_threaded):
    """The pool's threads do not survive a fork; the child starts its own, and does not
    hang."""
    frames, times = _hard_sequence(rng, 12)
    parent = _structured_bytes(_events(PRESETS["clean"], frames, times, 2))  # pool started
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_child, args=(queue, frames, times))
    child.start()
    try:
        got = queue.get(timeout=60)
    finally:
        child.join(timeout=10)
        if child.is_alive():
            child.kill()
    assert got == parent


@settings(max_examples=60, deadline=None)
@given(n_px=st.integers(16, 100_000), n_blocks=st.integers(1, 64))
def test_block_edges_cover_the_pixels_on_aligned_steps(n_px, n_blocks):
    n_blocks = min(n_blocks, n_px // 16)
    edges = threaded.block_edges(n_px, n_blocks)
    assert edges.shape == (n_blocks + 1,)
    assert edges[0] == 0 and edges[-1] == n_px
    assert np.all(np.diff(edges) >= 16)
    assert np.all(edges[:-1] % 16 == 0)
    widths = np.diff(edges[:-1])
    if len(widths):
        assert widths.max() - widths.min() <= 16


@settings(max_examples=40, deadline=None)
@given(n_items=st.integers(0, 40), n_threads=st.integers(1, 4), slow=st.integers(0, 39))
def test_parallel_does_every_item_once(n_items, n_threads, slow):
    done, lock = [], threading.Lock()

    def work(i: int) -> None:
        if i == slow:
            threading.Event().wait(0.002)  # one slow item: the others steal around it
        with lock:
            done.append(i)

    threaded.parallel(work, n_items, n_threads)
    assert sorted(done) == list(range(n_items))


def test_parallel_raises_the_error_after_every_item_ran():
    done = []

    def work(i: int) -> None:
        done.append(i)
        if i == 3:
            raise ValueError("item 3 failed")

    with pytest.raises(ValueError, match="item 3 failed"):
        threaded.parallel(work, 8, 2)
    assert sorted(done) == list(range(8))


def test_intervals_over_32_bits_of_microseconds_are_refused():
    frames = np.full((2, 3, 4), 0.5, np.float32)
    sim = EventSimulator.from_preset("clean", 3, 4)
    with pytest.raises(EventsError, match="at most 4294967295 us"):
        sim.simulate(frames, np.array([0, 1 << 32]))
    sim.reset(frames[0], 0)
    with pytest.raises(EventsError, match="71 minutes"):
        sim.step(frames[1], 1 << 33)
    assert len(sim.simulate(frames, np.array([0, (1 << 32) - 1]))) == 0


def test_two_simulators_on_two_python_threads(rng, always_threaded):
    """Callers on their own Python threads share the pool (of different sizes) and each gets
    its own bytes."""
    frames, times = _hard_sequence(rng, 16)
    want = {t: _structured_bytes(_events(STRONG, frames, times, 1, seed=t)) for t in (2, 3)}
    got, errors = {}, []

    def call(t: int) -> None:
        try:
            for _ in range(3):
                got[t] = _structured_bytes(_events(STRONG, frames, times, t, seed=t))
        except BaseException as exc:  # reported below
            errors.append(exc)

    callers = [threading.Thread(target=call, args=(t,)) for t in (2, 3)]
    for c in callers:
        c.start()
    for c in callers:
        c.join(timeout=60)
    assert not errors and got == want
