"""Tests of the non-learned high-pass filter reconstructor."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, EventsError, ShapeError
from evstereo.events import Events
from evstereo.recon import FilterConfig, FilterReconstructor, build
from evstereo.recon.filter import integrate_events, integrate_voxel, state_to_image


def _reference_filter(x, y, t, p, height, width, t_end, contrast, alpha):
    """Event-by-event filter with a per-pixel last-update time (slow, for checking)."""
    state = np.zeros((height, width))
    last = np.zeros((height, width))
    for xi, yi, ti, pi in zip(x, y, t, p, strict=True):
        state[yi, xi] *= np.exp(-alpha * 1e-6 * (ti - last[yi, xi]))
        last[yi, xi] = ti
        state[yi, xi] += contrast * pi
    return state * np.exp(-alpha * 1e-6 * (t_end - last))


def test_integrate_events_matches_event_by_event_reference(rng) -> None:
    n, height, width = 400, 4, 5
    t = np.sort(rng.integers(0, 300_000, n))
    x, y = rng.integers(0, width, n), rng.integers(0, height, n)
    p = rng.choice([-1, 1], n)
    state = integrate_events(
        np.zeros((height, width)), x, y, t, p,
        t_state_us=0, t_end_us=310_000, contrast=0.2, cutoff_rad_s=5.0,
    )  # fmt: skip
    expected = _reference_filter(x, y, t, p, height, width, 310_000, 0.2, 5.0)
    np.testing.assert_allclose(state, expected, rtol=1e-10, atol=1e-12)
    # in two halves gives the same state
    half = np.searchsorted(t, 150_000)
    kw = {"contrast": 0.2, "cutoff_rad_s": 5.0}
    s1 = integrate_events(
        np.zeros((height, width)), x[:half], y[:half], t[:half], p[:half],
        t_state_us=0, t_end_us=150_000, **kw,
    )  # fmt: skip
    s2 = integrate_events(
        s1, x[half:], y[half:], t[half:], p[half:], t_state_us=150_000, t_end_us=310_000, **kw
    )
    np.testing.assert_allclose(s2, expected, rtol=1e-10, atol=1e-12)


def test_integrate_events_rejects_events_outside_interval() -> None:
    kw = {"contrast": 0.2, "cutoff_rad_s": 5.0}
    with pytest.raises(EventsError, match=r"must lie in \[10, 20\]"):
        integrate_events(np.zeros((1, 1)), [0], [0], [25], [1], t_state_us=10, t_end_us=20, **kw)
    with pytest.raises(EventsError, match="before"):
        integrate_events(np.zeros((1, 1)), [], [], [], [], t_state_us=10, t_end_us=5, **kw)


def test_on_brighter_than_off_and_decay_to_mid_gray() -> None:
    # pixel (0, 0): 10 ON events, pixel (0, 2): 10 OFF events, pixel (0, 1): none
    t = np.arange(10) * 1_000
    all_t = np.r_[t, t + 1]
    order = np.argsort(all_t, kind="stable")
    events = Events(
        x=np.r_[np.zeros(10), np.full(10, 2)][order],
        y=np.zeros(20),
        t=all_t[order],
        p=np.r_[np.ones(10), -np.ones(10)][order],
        height=2,
        width=3,
    )
    rec = build("filter")
    images = rec.reconstruct(events, [10_000, 20_000, 3_000_000])
    assert images.shape == (3, 2, 3) and images.dtype == np.float32
    now = images[0]
    assert now[0, 0] > now[0, 1] > now[0, 2]
    assert now[0, 1] == pytest.approx(0.5)
    assert now[0, 0] == pytest.approx(1.0, abs=1e-3) and now[0, 2] == pytest.approx(0.0, abs=1e-3)
    # three seconds later (e^-15 of the state is left): everything is mid gray
    np.testing.assert_allclose(images[2], 0.5, atol=1e-4)
    # the decay is monotone: the ON pixel's state shrinks toward 0
    state_early = integrate_events(
        np.zeros((2, 3)), events.x, events.y, events.t, events.p,
        t_state_us=0, t_end_us=10_000, contrast=0.2, cutoff_rad_s=5.0,
    )  # fmt: skip
    assert state_early[0, 0] == pytest.approx(0.2 * np.exp(-5e-6 * (10_000 - t)).sum(), rel=1e-12)
    assert state_early[0, 2] == pytest.approx(
        -0.2 * np.exp(-5e-6 * (10_000 - t - 1)).sum(), rel=1e-12
    )


def test_window_us_counts_each_event_once() -> None:
    events = Events(x=[0, 0], y=[0, 0], t=[100, 200], p=[1, 1], height=1, width=2)
    rec = FilterReconstructor(FilterConfig(cutoff_rad_s=0.0, output_quantile=1.0))
    # overlapping windows of 1000 us: event at 100 is seen once, not twice
    rec.reconstruct(events, [150, 250], window_us=1_000)
    assert rec._state[0, 0, 0] == pytest.approx(0.4)


def test_step_with_voxel_matches_events_at_bin_times() -> None:
    # events exactly at the bin times of a 3-bin voxel over 100 ms: bins are exact
    cfg = FilterConfig()
    voxel = np.zeros((1, 3, 1, 2))
    voxel[0, 0, 0, 0] = 2.0  # two ON events at t = 0
    voxel[0, 2, 0, 1] = -1.0  # one OFF event at t = 100 ms
    state = integrate_voxel(
        np.zeros((1, 1, 2)), voxel, duration_us=100_000, contrast=0.2, cutoff_rad_s=5.0
    )
    exact = integrate_events(
        np.zeros((1, 2)), [0, 0, 1], [0, 0, 0], [0, 0, 100_000], [1, 1, -1],
        t_state_us=0, t_end_us=100_000, contrast=0.2, cutoff_rad_s=5.0,
    )  # fmt: skip
    np.testing.assert_allclose(state[0], exact)
    rec = FilterReconstructor(cfg)
    image = rec.step(torch.from_numpy(voxel).float(), duration_us=100_000)
    assert image.shape == (1, 1, 1, 2) and image.dtype == torch.float32
    assert image[0, 0, 0, 0] > 0.5 > image[0, 0, 0, 1]
    # without events the next steps decay the state
    before = np.abs(rec._state).max()
    rec.step(torch.zeros(3, 1, 2))
    assert np.abs(rec._state).max() < before
    rec.reset()
    torch.testing.assert_close(rec.step(torch.from_numpy(voxel).float(), duration_us=1e5), image)
    with pytest.raises(ShapeError, match="call reset"):
        rec.step(torch.zeros(3, 2, 2))
    with pytest.raises(ShapeError, match="floating-point"):
        rec.step(np.zeros((3, 1, 2)))  # type: ignore[arg-type]


def test_state_to_image_bounds_and_symmetry() -> None:
    state = np.array([[[-3.0, -0.1, 0.0, 0.1, 3.0]]])
    image = state_to_image(state, quantile=0.5, min_range=0.2)
    assert image.dtype == np.float32 and image.min() >= 0 and image.max() <= 1
    np.testing.assert_allclose(image[0, 0], [0.0, 0.25, 0.5, 0.75, 1.0])


def test_filter_config_checks() -> None:
    with pytest.raises(ConfigError, match="contrast must be positive"):
        FilterConfig(contrast=0.0)
    with pytest.raises(ConfigError, match="output_quantile"):
        FilterConfig(output_quantile=1.5)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    split=st.floats(0.0, 1.0),
    cutoff=st.floats(0.0, 50.0),
)
def test_filter_state_does_not_depend_on_where_the_stream_is_split(seed, split, cutoff) -> None:
    rng = np.random.default_rng(seed)
    n, height, width, end = 50, 3, 4, 100_000
    t = np.sort(rng.integers(0, end, n))
    x, y, p = rng.integers(0, width, n), rng.integers(0, height, n), rng.choice([-1, 1], n)
    kw = {"contrast": 0.2, "cutoff_rad_s": cutoff}
    whole = integrate_events(
        np.zeros((height, width)), x, y, t, p, t_state_us=0, t_end_us=end, **kw
    )
    t_split = int(split * end)
    i = np.searchsorted(t, t_split)
    first = integrate_events(
        np.zeros((height, width)), x[:i], y[:i], t[:i], p[:i], t_state_us=0, t_end_us=t_split, **kw
    )
    both = integrate_events(
        first, x[i:], y[i:], t[i:], p[i:], t_state_us=t_split, t_end_us=end, **kw
    )
    np.testing.assert_allclose(both, whole, rtol=1e-9, atol=1e-12)
