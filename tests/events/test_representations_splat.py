"""Bilinear splatting of events at real-valued positions: known values and properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, EmptyWindowError, EventsError
from evstereo.events import (
    Events,
    splat_count_image,
    splat_voxel_grid,
    to_count_image,
    to_voxel_grid,
    voxel_grid_from_arrays,
)


@st.composite
def float_events(draw, max_events: int = 40):
    """``(x, y, t, p, H, W)``: positions anywhere in the view's pixels, half a pixel of border
    included, times sorted."""
    height = draw(st.integers(1, 6))
    width = draw(st.integers(1, 7))
    n = draw(st.integers(1, max_events))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    x = rng.uniform(-0.5, width - 0.5, n)
    y = rng.uniform(-0.5, height - 0.5, n)
    t = np.sort(rng.integers(0, draw(st.integers(0, 10_000)) + 1, n)).astype(np.int64)
    p = rng.choice(np.array([-1, 1], np.int8), n)
    return x, y, t, p, height, width


@st.composite
def integer_events(draw) -> Events:
    height = draw(st.integers(1, 6))
    width = draw(st.integers(1, 7))
    n = draw(st.integers(1, 60))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    return Events(
        x=rng.integers(0, width, n),
        y=rng.integers(0, height, n),
        t=np.sort(rng.integers(0, draw(st.integers(1, 10_000)), n)),
        p=rng.choice(np.array([-1, 1], np.int8), n),
        height=height,
        width=width,
    )


# --- known values -----------------------------------------------------------------------------


def test_one_event_between_four_pixels():
    grid = splat_voxel_grid([0.25], [0.5], [0], [1], 1, 2, 2, normalize=False)
    np.testing.assert_allclose(grid[0], [[0.375, 0.125], [0.375, 0.125]], atol=1e-7)
    counts = splat_count_image([1.75], [0.0], [-1], 1, 3)
    np.testing.assert_allclose(counts, [[[0.0, 0.0, 0.0]], [[0.0, 0.25, 0.75]]], atol=1e-7)


def test_time_and_space_both_bilinear():
    # t* = (2 - 1) t / 10 = 0, 0.5, 1: the middle event half to bin 0, half to bin 1, each
    # half split between columns 1 and 2
    x, y, t, p = [0.0, 1.5, 0.0], [0.0, 0.0, 0.0], [0, 5, 10], [1, -1, 1]
    grid = splat_voxel_grid(x, y, t, p, 2, 1, 3, normalize=False)
    expected = [[[1.0, -0.25, -0.25]], [[1.0, -0.25, -0.25]]]
    np.testing.assert_allclose(grid, expected, atol=1e-7)


def test_half_pixel_border_goes_to_the_border_pixel():
    counts = splat_count_image([-0.5, 2.5], [1.5, -0.5], [1, 1], 2, 3)
    np.testing.assert_array_equal(counts[0], [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


# --- properties -------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(float_events(), st.integers(1, 5))
def test_mass_is_conserved(sample, num_bins):
    x, y, t, p, H, W = sample
    grid = splat_voxel_grid(x, y, t, p, num_bins, H, W, normalize=False)
    assert grid.shape == (num_bins, H, W) and grid.dtype == np.float32
    assert grid.sum(dtype=np.float64) == pytest.approx(float(p.sum()), abs=1e-4)
    counts = splat_count_image(x, y, p, H, W)
    assert counts.min() >= 0.0
    assert counts[0].sum(dtype=np.float64) == pytest.approx(np.sum(p > 0), abs=1e-4)
    assert counts[1].sum(dtype=np.float64) == pytest.approx(np.sum(p < 0), abs=1e-4)


@settings(max_examples=60, deadline=None)
@given(float_events())
def test_centre_of_mass_is_kept(sample):
    x, y, _, p, H, W = sample
    counts = splat_count_image(x, y, np.ones_like(p), H, W)[0].astype(np.float64)
    rows, cols = np.mgrid[0:H, 0:W]
    total = counts.sum()
    assert (counts * cols).sum() / total == pytest.approx(np.clip(x, 0, W - 1).mean(), abs=1e-4)
    assert (counts * rows).sum() / total == pytest.approx(np.clip(y, 0, H - 1).mean(), abs=1e-4)


@settings(max_examples=60, deadline=None)
@given(integer_events(), st.integers(1, 5), st.booleans())
def test_integer_positions_give_the_old_grid_exactly(events, num_bins, normalize):
    for x, y in ((events.x, events.y), (events.x.astype(np.float32), events.y.astype(np.float64))):
        grid = splat_voxel_grid(
            x, y, events.t, events.p, num_bins, events.height, events.width, normalize=normalize
        )
        assert grid.tobytes() == to_voxel_grid(events, num_bins, normalize).tobytes()
        counts = splat_count_image(x, y, events.p, events.height, events.width)
        assert counts.tobytes() == to_count_image(events).tobytes()


@settings(max_examples=40, deadline=None)
@given(integer_events(), st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_float_columns_whole_rows_give_the_column_splat_exactly(events, num_bins, seed):
    x = np.random.default_rng(seed).uniform(0, events.width - 1, len(events))
    args = (x, events.y, events.t, events.p, num_bins, events.height, events.width)
    assert splat_voxel_grid(*args).tobytes() == voxel_grid_from_arrays(*args).tobytes()


@settings(max_examples=30, deadline=None)
@given(float_events())
def test_inputs_not_modified(sample):
    x, y, t, p, H, W = sample
    copies = [a.copy() for a in (x, y, t, p)]
    splat_voxel_grid(x, y, t, p, 3, H, W)
    splat_count_image(x, y, p, H, W)
    for a, b in zip((x, y, t, p), copies, strict=True):
        np.testing.assert_array_equal(a, b)


# --- errors -----------------------------------------------------------------------------------


def test_bad_input_is_refused_with_what_to_do():
    with pytest.raises(EventsError, match=r"x must be finite and lie in \[-0.5, 2.5\]"):
        splat_count_image([2.6], [0.0], [1], 1, 3)
    with pytest.raises(EventsError, match="drop the events outside the view"):
        splat_voxel_grid([0.0], [np.nan], [0], [1], 2, 2, 2)
    with pytest.raises(EventsError, match="one length"):
        splat_count_image([0.0, 1.0], [0.0], [1], 2, 2)
    with pytest.raises(EventsError, match="sorted"):
        splat_voxel_grid([0.0, 0.0], [0.0, 0.0], [5, 1], [1, 1], 2, 1, 1)
    with pytest.raises(EventsError, match="outside the voxel window"):
        splat_voxel_grid([0.0], [0.0], [50], [1], 2, 1, 1, t_start_us=0, t_end_us=10)
    with pytest.raises(ConfigError, match="num_bins"):
        splat_voxel_grid([0.0], [0.0], [0], [1], 0, 1, 1)
    with pytest.raises(EmptyWindowError, match="allow_empty"):
        splat_voxel_grid([], [], [], [], 2, 1, 1)
    empty = splat_voxel_grid([], [], [], [], 2, 3, 4, allow_empty=True)
    assert empty.shape == (2, 3, 4) and not empty.any()
    assert splat_count_image([], [], [], 3, 4).shape == (2, 3, 4)
