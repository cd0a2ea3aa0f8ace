"""The numba backend's pixel blocks (threads): any number of blocks gives the single-block
bytes, which are the numpy path's, in batch and streaming form, with every effect on."""

from __future__ import annotations

import multiprocessing
import os
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, ShapeError
from evstereo.events import Events
from evstereo.sim import EventSimulator, SimulatorConfig
from evstereo.sim import simulator as simulator_module


def _sim(config: SimulatorConfig, height: int, width: int, blocks: int, **kw) -> EventSimulator:
    """A numba simulator cut into ``blocks`` pixel blocks, however small the sensor."""
    sim = EventSimulator(config, height, width, seed=kw.pop("seed", 3), threads=blocks, **kw)
    sim._min_block_px = 1
    sim._blocks_per_thread = 1
    return sim


def _bytes(ev: Events) -> bytes:
    return ev.to_structured().tobytes()


def _frames(rng: np.random.Generator, n: int, height: int, width: int) -> np.ndarray:
    """Smooth motion plus what stresses the kernels: zeros, dark pixels, flashes, a static
    patch."""
    yy, xx = np.mgrid[0:height, 0:width]
    phase = rng.random(2) * 6.28
    speed = rng.uniform(0.2, 2.0)
    f = np.asarray(
        [
            0.5 + 0.45 * np.sin(0.9 * (xx - speed * i) + phase[0]) * np.cos(0.6 * yy + phase[1])
            for i in range(n)
        ],
        np.float32,
    )
    f[:, : max(1, height // 3), : max(1, width // 3)] *= 0.08  # below the knee
    f[::3, 0, 0] = 0.0
    f[n // 2 :: 3, -1, :] = 0.97  # flashes: many thresholds in one interval
    return f


CONFIGS = st.builds(
    SimulatorConfig,
    threshold_on=st.sampled_from([0.05, 0.2]),
    threshold_off=st.sampled_from([0.07, 0.2]),
    threshold_sigma=st.sampled_from([0.0, 0.03]),
    refractory_us=st.sampled_from([0, 150, 900]),
    leak_rate_hz=st.sampled_from([0.0, 4.0]),
    shot_noise_rate_hz=st.sampled_from([0.0, 30.0]),
    cutoff_hz=st.sampled_from([0.0, 60.0]),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    config=CONFIGS,
    height=st.integers(1, 7),
    width=st.integers(1, 9),
    n_frames=st.integers(2, 21),
    blocks=st.integers(2, 12),
    long_gaps=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_blocks_equal_one_block_equal_numpy(
    config, height, width, n_frames, blocks, long_gaps, seed
):
    rng = np.random.default_rng(seed)
    frames = _frames(rng, n_frames, height, width)
    high = 120_000 if long_gaps else 3_000  # over 65.536 ms: the argsort path of the sort
    times = np.cumsum(rng.integers(100, high, n_frames)).astype(np.int64)
    numpy_ev = EventSimulator(config, height, width, seed=seed, backend="numpy").simulate(
        frames, times
    )
    one = _sim(config, height, width, 1, seed=seed)
    many = _sim(config, height, width, blocks, seed=seed)
    one_ev, many_ev = one.simulate(frames, times), many.simulate(frames, times)
    assert len(one._blocks) == 1
    assert len(many._blocks) == min(blocks, height * width)  # more blocks than rows too
    assert _bytes(one_ev) == _bytes(numpy_ev)
    assert _bytes(many_ev) == _bytes(numpy_ev)
    # streaming on blocks, cut into steps: the same bytes again
    many.reset(frames[0], int(times[0]))
    steps = [many.step(frames[i], int(times[i])) for i in range(1, n_frames)]
    assert _bytes(Events.concatenate(steps)) == _bytes(numpy_ev)


def test_every_effect_strong_on_odd_blocks(rng):
    """Thresholds small (several events per pixel), everything on, uneven intervals around
    the chunk boundary, 7 blocks over 13x11 pixels (odd sizes)."""
    config = SimulatorConfig(
        threshold_on=0.05,
        threshold_off=0.06,
        threshold_sigma=0.02,
        refractory_us=400,
        leak_rate_hz=6.0,
        shot_noise_rate_hz=25.0,
        cutoff_hz=90.0,
    )
    n = 2 * simulator_module._CHUNK_FRAMES + 3
    frames = _frames(rng, n, 13, 11)
    times = np.cumsum(rng.integers(200, 4_000, n)).astype(np.int64)
    times[n // 2 :] += 3_000_000  # a 3 s gap: the leak drift is folded in (rebase)
    ref = EventSimulator(config, 13, 11, seed=5, backend="numpy").simulate(frames, times)
    got = _sim(config, 13, 11, 7, seed=5).simulate(frames, times)
    assert len(ref) > 2000 and np.any(ref.p == -1)
    assert _bytes(got) == _bytes(ref)


def test_blocks_identical_when_buffers_grow():
    """Far more events per block than its initial buffers hold, in one interval."""
    frames = np.empty((3, 40, 50), np.float32)
    frames[0], frames[1], frames[2] = 0.001, 1.0, 0.02
    config = SimulatorConfig(threshold_sigma=0.01, threshold_on=0.05, threshold_off=0.05)
    times = np.arange(3, dtype=np.int64) * 1000
    ref = EventSimulator(config, 40, 50, backend="numpy").simulate(frames, times)
    sim = _sim(config, 40, 50, 3, seed=0)
    got = sim.simulate(frames, times)
    assert len(ref) > 40 * 50 * 20
    assert _bytes(got) == _bytes(ref)
    assert sim._blocks[0].xy.size >= len(ref) // 3  # the block's buffers grew


def test_default_threads_and_block_sizes():
    small = EventSimulator.from_preset("clean", 8, 8)
    assert small.threads >= 1
    small.reset(np.full((8, 8), 0.5, np.float32), 0)
    assert len(small._blocks) == 1  # small sensors stay on the calling thread
    assert EventSimulator.from_preset("clean", 200, 200, threads=1).n_blocks == 1
    big = EventSimulator.from_preset("clean", 200, 200, threads=2)
    big._blocks_per_thread = 2
    big.reset(np.full((200, 200), 0.5, np.float32), 0)
    bounds = [(b.p0, b.p1) for b in big._blocks]
    assert bounds == [(0, 10_000), (10_000, 20_000), (20_000, 30_000), (30_000, 40_000)]
    capped = EventSimulator.from_preset("clean", 200, 200, threads=16)
    assert capped.n_blocks == 40_000 // simulator_module._MIN_BLOCK_PX  # blocks >= 8192 px


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "2"])
def test_bad_threads(bad):
    with pytest.raises(ConfigError, match="threads must be a positive integer or None"):
        EventSimulator.from_preset("clean", 4, 4, threads=bad)


def test_bad_frame_on_blocks_names_the_values():
    sim = _sim(SimulatorConfig(), 3, 4, 3)
    good = np.full((3, 3, 4), 0.5, dtype=np.float32)
    nan = good.copy()
    nan[2, 2, 3] = np.nan  # in the last block
    with pytest.raises(ShapeError, match="frame holds NaN"):
        sim.simulate(nan, np.arange(3) * 1000)
    high = good.copy()
    high[1, 0, 0] = 6.0  # in the first block
    with pytest.raises(ShapeError, match=r"frame must lie in \[0, 1\], got values in \[0.5, 6"):
        sim.simulate(high, np.arange(3) * 1000)
    sim.reset(good[0], 10)
    with pytest.raises(ShapeError, match=r"\[0, 1\]"):
        sim.step(good[1] * np.float32(3.0), 20)
    sim.reset(good[0], 10)  # a rejected frame may have moved the state: reset restarts
    assert len(sim.step(good[1], 20)) == 0


def test_simulators_in_several_threads_share_the_pool(rng):
    """Two callers' simulations running at once (both on the shared worker threads) give
    their serial bytes."""
    frames = _frames(rng, 12, 9, 10)
    times = np.arange(12, dtype=np.int64) * 700
    config = SimulatorConfig(threshold_on=0.08, threshold_off=0.08, refractory_us=100)
    expected = _bytes(_sim(config, 9, 10, 4).simulate(frames, times))
    results: list[bytes] = []

    def work() -> None:
        results.append(_bytes(_sim(config, 9, 10, 4).simulate(frames, times)))

    workers = [threading.Thread(target=work) for _ in range(3)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert results == [expected] * 3


@settings(max_examples=60, deadline=None)
@given(
    n_px=st.integers(1, 200_000),
    n_blocks=st.integers(2, 9),
    data=st.data(),
)
def test_balanced_edges_cover_every_pixel(n_px, n_blocks, data):
    n_blocks = min(n_blocks, n_px) if n_px > 1 else 2
    if n_px < n_blocks:
        return
    edges = [n_px * b // n_blocks for b in range(n_blocks + 1)]
    events = data.draw(st.lists(st.integers(0, 10**6), min_size=n_blocks, max_size=n_blocks))
    new = simulator_module._balanced_edges(edges, events)
    assert new[0] == 0 and new[-1] == n_px and len(new) == n_blocks + 1
    assert all(b > a for a, b in zip(new[:-1], new[1:], strict=True))  # no empty block
    if n_px >= 64 * n_blocks:
        assert all(e % 16 == 0 for e in new[1:-1])


def test_balanced_edges_move_work_off_the_busy_block():
    # the second half fires 20k events, the first none: it gets fewer pixels
    new = simulator_module._balanced_edges([0, 50_000, 100_000], [0, 20_000])
    busy = 50_000 + simulator_module._EVENT_COST * 20_000  # the second block's work
    # half the work lies left of the new edge, at the second block's work per pixel
    expected = 50_000 + ((50_000 + busy) / 2 - 50_000) / (busy / 50_000)
    assert new[1] > 50_000
    assert abs(new[1] - expected) <= 8
    assert simulator_module._balanced_edges([0, 50_000, 100_000], [7, 7]) == [0, 50_000, 100_000]


def _forked_bytes(queue) -> None:  # runs in a forked child
    frames = _frames(np.random.default_rng(4), 10, 8, 9)
    sim = _sim(SimulatorConfig(threshold_on=0.1, threshold_off=0.1), 8, 9, 3)
    queue.put(_bytes(sim.simulate(frames, np.arange(10, dtype=np.int64) * 900)))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_forked_child_simulates_on_its_own_threads():
    """The shared worker threads do not survive fork: a child gets its own."""
    frames = _frames(np.random.default_rng(4), 10, 8, 9)
    sim = _sim(SimulatorConfig(threshold_on=0.1, threshold_off=0.1), 8, 9, 3)
    expected = _bytes(sim.simulate(frames, np.arange(10, dtype=np.int64) * 900))  # pool up
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_forked_bytes, args=(queue,))
    child.start()
    got = queue.get(timeout=60)
    child.join(timeout=60)
    assert child.exitcode == 0
    assert got == expected


def test_concurrently_results_in_block_order_and_errors_raised():
    calls = []
    results, useless = simulator_module._concurrently(
        lambda b: b * b, 7, lambda: calls.append("extra"), threads=3
    )
    assert results == [b * b for b in range(7)] and calls == ["extra"]
    assert isinstance(useless, bool)
    assert simulator_module._concurrently(lambda b: b, 3, lambda: None, 1) == ([0, 1, 2], False)

    def fail(b: int) -> int:
        if b == 4:
            raise ValueError("block 4")
        return b

    for threads in (1, 3):
        with pytest.raises(ValueError, match="block 4"):
            simulator_module._concurrently(fail, 6, lambda: None, threads)


def test_after_a_stall_passes_run_alone_with_the_same_bytes(rng):
    frames = _frames(rng, 40, 9, 10)
    times = np.arange(40, dtype=np.int64) * 800
    config = SimulatorConfig(threshold_on=0.08, threshold_off=0.08, refractory_us=150)
    expected = _bytes(_sim(config, 9, 10, 1).simulate(frames, times))
    sim = _sim(config, 9, 10, 3)
    sim._solo[0] = 2  # as if threads had just not paid: two passes alone, then threads again
    assert _bytes(sim.simulate(frames, times)) == expected
    # 3 event passes (3 chunks): 2 alone, 1 on threads (if they do not pay, as on a busy
    # machine or with this tiny sensor: 16 alone next)
    assert sim._solo[0] in (0, simulator_module._SOLO_CHUNKS)
