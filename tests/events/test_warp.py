"""Warping right-view events into the left view by disparity."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ShapeError
from evstereo.events import (
    Events,
    to_count_image,
    to_voxel_grid,
    voxel_grid_from_arrays,
    warp_by_disparity,
    warp_by_disparity_subpixel,
)
from evstereo.geometry import warp_left_to_right
from evstereo.testing import random_events


def test_zero_disparity_is_identity(events):
    warped = warp_by_disparity(events, np.zeros(events.sensor_size, np.float32))
    assert warped.equals(events)
    sub = warp_by_disparity_subpixel(events, np.zeros(events.sensor_size))
    np.testing.assert_array_equal(sub.x, events.x.astype(np.float64))
    np.testing.assert_array_equal(sub.index, np.arange(len(events)))


def test_constant_disparity_shifts_x(events):
    shift = 4
    warped = warp_by_disparity(events, np.full(events.sensor_size, float(shift)))
    kept = events.x.astype(int) + shift < events.width
    np.testing.assert_array_equal(warped.x, events.x[kept] + shift)
    for name in ("y", "t", "p"):
        np.testing.assert_array_equal(getattr(warped, name), getattr(events, name)[kept])
    assert warped.x.dtype == np.uint16 and warped.sensor_size == events.sensor_size


def test_invalid_disparity_drops_events():
    ev = Events(x=[0, 1, 2, 3], y=[0, 0, 0, 0], t=[0, 1, 2, 3], p=[1, 1, -1, -1], height=1, width=6)
    disparity = np.array([[np.nan, 1.0, np.inf, -np.inf, 0.0, 0.0]])
    warped = warp_by_disparity(ev, disparity)
    assert warped.x.tolist() == [2] and warped.t.tolist() == [1]
    assert warp_by_disparity_subpixel(ev, disparity).index.tolist() == [1]


@pytest.mark.parametrize(
    "rounding, expected",
    [("nearest", [1, 2, 2, 0]), ("floor", [1, 1, 1, 0]), ("ceil", [2, 2, 2, 0])],
)
def test_rounding_modes(rounding, expected):
    ev = Events(x=[0, 0, 0, 1], y=[0, 1, 2, 3], t=[0, 1, 2, 3], p=[1] * 4, height=4, width=4)
    disparity = np.zeros((4, 4))
    disparity[:, 0] = [1.4, 1.5, 1.6, 0.0]
    disparity[3, 1] = -0.6  # nearest: floor(0.9) = 0 -> x 0; floor: 0; ceil: 1 - 0.6 -> 1
    warped = warp_by_disparity(ev, disparity, rounding=rounding)
    expected = expected[:3] + [{"nearest": 0, "floor": 0, "ceil": 1}[rounding]]
    assert warped.x.tolist() == expected


def test_rounding_drops_only_what_rounds_outside():
    ev = Events(x=[0, 0], y=[0, 1], t=[0, 1], p=[1, 1], height=2, width=3)
    disparity = np.array([[2.4, 0, 0], [2.6, 0, 0]])
    assert warp_by_disparity(ev, disparity).x.tolist() == [2]  # 2.6 rounds to 3 = W
    assert warp_by_disparity(ev, disparity, rounding="floor").x.tolist() == [2, 2]
    assert len(warp_by_disparity_subpixel(ev, disparity)) == 0  # both > W - 1 = 2


def test_bad_arguments(events):
    with pytest.raises(ShapeError, match=r"\(H, W\) = \(20, 30\), got \(30, 20\)"):
        warp_by_disparity(events, np.zeros((30, 20)))
    with pytest.raises(ValueError, match=r"rounding must be one of \['nearest', 'floor', 'ceil'\]"):
        warp_by_disparity(events, np.zeros((20, 30)), rounding="round")


def test_target_sensor_size(events):
    shift = np.full(events.sensor_size, 10.0)
    wider = warp_by_disparity(events, shift, width=40)
    assert len(wider) == len(events) and wider.sensor_size == (20, 40)
    shorter = warp_by_disparity(events, np.zeros(events.sensor_size), height=10)
    assert shorter.sensor_size == (10, 30) and shorter.y.max() < 10
    assert len(shorter) == np.sum(events.y < 10)
    # The result is a valid container: re-validating it raises nothing.
    Events(shorter.x, shorter.y, shorter.t, shorter.p, shorter.height, shorter.width)


def test_input_not_modified(events):
    x = events.x.copy()
    disparity = np.full(events.sensor_size, 2.0)
    before = disparity.copy()
    warp_by_disparity(events, disparity)
    np.testing.assert_array_equal(events.x, x)
    np.testing.assert_array_equal(disparity, before)


def test_event_warp_agrees_with_image_warp(rng):
    """C_l(x + D^r(x)) = C_r(x): sampling the left count image at x + D^r with the image warp
    (warp_left_to_right) gives back the right count image wherever the sample is valid."""
    H, W = 12, 40
    ev = random_events(rng, 3000, H, W, 10_000)
    cols = np.arange(W)[None, :]
    rows = np.arange(H)[:, None]
    # Integer disparity, non-decreasing along each row, so x -> x + D is one-to-one.
    disparity = (cols // 7 + rows % 3).astype(np.float32)
    disparity[4:6, 10:20] = np.nan  # an invalid patch
    warped = warp_by_disparity(ev, disparity)
    counts_right = to_count_image(ev)  # (2, H, W)
    counts_left = to_count_image(warped)
    assert counts_left.sum() < counts_right.sum()  # some events left the view or were invalid

    finite = np.isfinite(disparity)
    # float64 so that grid_sample's coordinate normalisation does not blur integer samples
    disp_t = torch.from_numpy(np.where(finite, disparity, 0.0).astype(np.float64))
    left_t = torch.from_numpy(counts_left.astype(np.float64))[None]  # (1, 2, H, W)
    sampled, valid = warp_left_to_right(left_t, disp_t.view(1, 1, H, W))
    mask = valid[0, 0].numpy() & finite
    assert mask.sum() > 0.5 * H * W
    np.testing.assert_allclose(sampled[0].numpy()[:, mask], counts_right[:, mask], atol=1e-9)
    # And the events dropped are exactly those of invalid or leaving pixels.
    kept = finite[ev.y, ev.x] & (ev.x + np.nan_to_num(disparity[ev.y, ev.x], nan=W) < W)
    assert len(warped) == int(kept.sum())


def test_subpixel_splat_matches_rounded_for_integer_disparity(events):
    disparity = np.full(events.sensor_size, 3.0)
    sub = warp_by_disparity_subpixel(events, disparity)
    rounded = warp_by_disparity(events, disparity)
    splat = voxel_grid_from_arrays(sub.x, sub.y, sub.t, sub.p, 5, sub.height, sub.width)
    np.testing.assert_allclose(splat, to_voxel_grid(rounded, 5), atol=1e-6)


def test_subpixel_keeps_fractional_columns():
    ev = Events(x=[1, 2], y=[0, 0], t=[0, 5], p=[1, -1], height=1, width=5)
    sub = warp_by_disparity_subpixel(ev, np.array([[0, 1.25, 0.5, 0, 0]]))
    assert sub.x.tolist() == [2.25, 2.5] and sub.x.dtype == np.float64
    grid = voxel_grid_from_arrays(sub.x, sub.y, sub.t, sub.p, 2, 1, 5, normalize=False)
    np.testing.assert_allclose(grid[:, 0], [[0, 0, 0.75, 0.25, 0], [0, 0, -0.5, -0.5, 0]])


# --- properties ---------------------------------------------------------------------------


@st.composite
def stream_and_disparity(draw):
    height, width = draw(st.integers(1, 6)), draw(st.integers(1, 12))
    n = draw(st.integers(0, 40))
    xs = draw(st.lists(st.integers(0, width - 1), min_size=n, max_size=n))
    ys = draw(st.lists(st.integers(0, height - 1), min_size=n, max_size=n))
    ts = sorted(draw(st.lists(st.integers(0, 1000), min_size=n, max_size=n)))
    ps = draw(st.lists(st.sampled_from([-1, 1]), min_size=n, max_size=n))
    values = st.one_of(st.floats(-3, 15, allow_nan=False), st.just(float("nan")))
    disp = draw(st.lists(values, min_size=height * width, max_size=height * width))
    ev = Events(x=xs, y=ys, t=ts, p=ps, height=height, width=width)
    return ev, np.array(disp).reshape(height, width)


@settings(max_examples=80, deadline=None)
@given(
    case=stream_and_disparity(),
    rounding=st.sampled_from(["nearest", "floor", "ceil"]),
    new_width=st.one_of(st.none(), st.integers(1, 20)),
)
def test_property_order_and_bounds(case, rounding, new_width):
    ev, disparity = case
    warped = warp_by_disparity(ev, disparity, rounding=rounding, width=new_width)
    assert len(warped) <= len(ev)
    assert np.all(np.diff(warped.t) >= 0)
    if len(warped):
        assert warped.x.max() < warped.width and warped.y.max() < warped.height
    sub = warp_by_disparity_subpixel(ev, disparity, width=new_width)
    assert np.all(np.diff(sub.t) >= 0) and np.all(np.diff(sub.index) > 0)
    assert np.all((sub.x >= 0) & (sub.x <= sub.width - 1))
    np.testing.assert_array_equal(sub.p, ev.p[sub.index])


@settings(max_examples=60, deadline=None)
@given(case=stream_and_disparity(), rounding=st.sampled_from(["nearest", "floor", "ceil"]))
def test_property_count_preserved_when_nothing_leaves(case, rounding):
    ev, disparity = case
    width = ev.width
    # Disparities that keep every event inside: 0 <= x + d <= W - 1 for every pixel.
    cols = np.arange(width)[None, :]
    safe = np.clip(np.nan_to_num(disparity, nan=0.0), -cols, width - 1 - cols)
    warped = warp_by_disparity(ev, safe, rounding=rounding)
    assert len(warped) == len(ev)
    np.testing.assert_array_equal(warped.t, ev.t)
    np.testing.assert_array_equal(warped.p, ev.p)
    assert int(to_count_image(warped).sum()) == len(ev)
