"""Voxel grid, count image and event frame: known values, invariants, torch, tonic, real data."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, EmptyWindowError, EventsError, ShapeError
from evstereo.events import (
    CountImage,
    EventFrame,
    Events,
    VoxelGrid,
    to_count_image,
    to_event_frame,
    to_voxel_grid,
    to_voxel_grid_torch,
    to_voxel_grid_torch_batched,
    voxel_grid_from_arrays,
)
from evstereo.testing import random_events


def torch_fields(ev: Events) -> tuple[torch.Tensor, ...]:
    return tuple(torch.from_numpy(a.astype(np.int64)) for a in (ev.x, ev.y, ev.t, ev.p))


def loop_reference(ev: Events, num_bins: int) -> np.ndarray:
    """A per-event loop written straight from the E2VID definition (un-normalised, float64)."""
    grid = np.zeros((num_bins, ev.height, ev.width))
    t = ev.t.astype(np.float64)
    span = t[-1] - t[0]
    for x, y, ti, p in zip(ev.x, ev.y, t, ev.p, strict=True):
        t_star = (num_bins - 1) * (ti - t[0]) / span if span > 0 else 0.0
        k = int(np.floor(t_star))
        delta = t_star - k
        grid[k, y, x] += p * (1 - delta)
        if k + 1 < num_bins:
            grid[k + 1, y, x] += p * delta
    return grid


# --- known values ------------------------------------------------------------------------


def three_events() -> Events:
    # t* = 2 (t - 0) / 10 = 0, 0.6, 2.0
    return Events(x=[0, 1, 1], y=[0, 0, 0], t=[0, 3, 10], p=[1, -1, 1], height=1, width=2)


def test_hand_computed_three_events_three_bins():
    grid = to_voxel_grid(three_events(), 3, normalize=False)
    expected = np.array(
        [
            [[1.0, -0.4]],  # event 0 all in bin 0; event 1 gives -(1 - 0.6) to bin 0
            [[0.0, -0.6]],  # event 1 gives -0.6 to bin 1
            [[0.0, 1.0]],  # event 2 at t* = 2 is all in the last bin
        ],
        dtype=np.float32,
    )
    assert grid.dtype == np.float32 and grid.shape == (3, 1, 2)
    np.testing.assert_allclose(grid, expected, atol=1e-7)


def test_hand_computed_normalised():
    grid = to_voxel_grid(three_events(), 3, normalize=True)
    nonzero = np.array([1.0, -0.4, -0.6, 1.0])
    mean = nonzero.mean()  # 0.25
    std = np.sqrt(np.mean(nonzero**2) - mean**2)  # population std, 0.7533...
    expected = np.array([[[1.0, -0.4]], [[0.0, -0.6]], [[0.0, 1.0]]])
    expected = np.where(expected != 0, (expected - mean) / std, 0.0)
    np.testing.assert_allclose(grid, expected, atol=1e-6)
    assert grid[1, 0, 0] == 0.0  # an empty cell stays empty


@pytest.mark.parametrize("num_bins", [1, 2, 3, 5, 9])
def test_matches_loop_reference(rng, num_bins):
    ev = random_events(rng, 400, 6, 7, 1000)
    grid = to_voxel_grid(ev, num_bins, normalize=False)
    np.testing.assert_allclose(grid, loop_reference(ev, num_bins), atol=1e-6)


# --- invariants ----------------------------------------------------------------------------


def test_positive_events_sum_to_count(rng):
    ev = random_events(rng, 500)
    positive = Events(x=ev.x, y=ev.y, t=ev.t, p=np.ones(len(ev), np.int8), height=20, width=30)
    grid = to_voxel_grid(positive, 5, normalize=False)
    assert grid.min() >= 0
    assert grid.sum(dtype=np.float64) == pytest.approx(500, abs=1e-4)


def test_signed_sum_is_polarity_sum_and_event_frame(rng):
    ev = random_events(rng, 500)
    grid = to_voxel_grid(ev, 4, normalize=False)
    assert grid.sum(dtype=np.float64) == pytest.approx(int(ev.p.sum()), abs=1e-4)
    np.testing.assert_allclose(grid.sum(axis=0), to_event_frame(ev), atol=1e-5)


def test_normalised_nonzero_cells_have_mean_zero_std_one(rng):
    ev = random_events(rng, 2000)
    grid = to_voxel_grid(ev, 5)
    raw = to_voxel_grid(ev, 5, normalize=False)
    cells = grid[raw != 0]
    assert np.array_equal(grid == 0, raw == 0)
    assert abs(cells.mean()) < 1e-5
    assert cells.std() == pytest.approx(1.0, abs=1e-5)


def test_large_absolute_timestamps_give_the_same_grid(rng):
    ev = random_events(rng, 300)
    far = ev.shifted(1_700_000_000_000_000)  # µs since 1970, about 2023
    np.testing.assert_allclose(
        to_voxel_grid(far, 5, normalize=False), to_voxel_grid(ev, 5, normalize=False), atol=1e-6
    )


# --- edge cases ------------------------------------------------------------------------------


def test_single_event_goes_to_bin_zero():
    ev = Events(x=[2], y=[1], t=[77], p=[-1], height=3, width=4)
    grid = to_voxel_grid(ev, 3, normalize=False)
    assert grid[0, 1, 2] == -1.0 and np.count_nonzero(grid) == 1
    # One non-zero cell has std 0: normalisation only removes the mean.
    assert np.count_nonzero(to_voxel_grid(ev, 3)) == 0


def test_events_at_one_time_all_in_bin_zero():
    ev = Events(x=[0, 1, 1], y=[0, 0, 0], t=[5, 5, 5], p=[1, 1, -1], height=1, width=2)
    grid = to_voxel_grid(ev, 4, normalize=False)
    np.testing.assert_array_equal(grid[0], [[1.0, 0.0]])  # +1 and -1 cancel at x = 1
    assert not grid[1:].any()


def test_empty_stream_raises_or_gives_zeros():
    ev = Events.empty(3, 4)
    with pytest.raises(EmptyWindowError, match="allow_empty"):
        to_voxel_grid(ev, 5)
    zeros = to_voxel_grid(ev, 5, allow_empty=True)
    assert zeros.shape == (5, 3, 4) and zeros.dtype == np.float32 and not zeros.any()


@pytest.mark.parametrize("num_bins", [0, -3, 2.5])
def test_bad_num_bins(num_bins, events):
    with pytest.raises(ConfigError, match="num_bins must be an integer >= 1"):
        to_voxel_grid(events, num_bins)
    with pytest.raises(ConfigError):
        VoxelGrid(num_bins=num_bins)


def test_explicit_window():
    ev = Events(x=[0, 0], y=[0, 0], t=[10, 15], p=[1, 1], height=1, width=1)
    # window [10, 20], 3 bins: t* = 2 (t - 10) / 10 = 0, 1.0
    grid = to_voxel_grid(ev, 3, normalize=False, t_start_us=10, t_end_us=20)
    np.testing.assert_allclose(grid[:, 0, 0], [1.0, 1.0, 0.0])
    with pytest.raises(EventsError, match="outside the voxel window"):
        to_voxel_grid(ev, 3, t_start_us=11, t_end_us=20)
    with pytest.raises(EventsError, match="must be after its start"):
        to_voxel_grid(ev, 3, t_start_us=20, t_end_us=20)


def test_window_of_a_stream(rng):
    ev = random_events(rng, 1000, span_us=50_000)
    part = ev.window(10_000, 20_000)
    grid = to_voxel_grid(part, 5, normalize=False, t_start_us=10_000, t_end_us=20_000)
    assert grid.sum(dtype=np.float64) == pytest.approx(int(part.p.sum()), abs=1e-4)


def test_inputs_not_modified(events):
    before = [a.copy() for a in (events.x, events.y, events.t, events.p)]
    to_voxel_grid(events, 5)
    for a, b in zip(before, (events.x, events.y, events.t, events.p), strict=True):
        np.testing.assert_array_equal(a, b)


# --- arrays and sub-pixel splatting ------------------------------------------------------------


def test_from_arrays_equals_events_path(events):
    grid = voxel_grid_from_arrays(events.x, events.y, events.t, events.p, 5, 20, 30)
    np.testing.assert_array_equal(grid, to_voxel_grid(events, 5))


def test_float_columns_are_splatted_bilinearly():
    grid = voxel_grid_from_arrays(
        np.array([0.25, 2.0]), [0, 0], [0, 10], [1, -1], 2, 1, 3, normalize=False
    )
    np.testing.assert_allclose(grid[:, 0], [[0.75, 0.25, 0.0], [0.0, 0.0, -1.0]], atol=1e-7)


def test_from_arrays_rejects_bad_input():
    with pytest.raises(EventsError, match="sorted"):
        voxel_grid_from_arrays([0, 0], [0, 0], [5, 1], [1, 1], 2, 1, 1)
    with pytest.raises(EventsError, match="real-valued x must lie"):
        voxel_grid_from_arrays(np.array([0.5]), [0], [0], [1], 2, 1, 1)
    with pytest.raises(EventsError, match="one length"):
        voxel_grid_from_arrays([0], [0, 0], [0], [1], 2, 1, 1)


# --- count image, event frame, transforms --------------------------------------------------------


def test_count_image_and_event_frame(events):
    counts = to_count_image(events)
    assert counts.shape == (2, 20, 30) and counts.dtype == np.float32
    assert counts[0].sum() == np.sum(events.p > 0) and counts[1].sum() == np.sum(events.p < 0)
    frame = to_event_frame(events)
    assert frame.shape == (20, 30) and frame.dtype == np.float32
    np.testing.assert_array_equal(frame, counts[0] - counts[1])
    assert not to_count_image(Events.empty(2, 3)).any()


def test_transforms_wrap_functions(events):
    np.testing.assert_array_equal(VoxelGrid(5)(events), to_voxel_grid(events, 5))
    np.testing.assert_array_equal(
        VoxelGrid(3, normalize=False)(events), to_voxel_grid(events, 3, normalize=False)
    )
    np.testing.assert_array_equal(CountImage()(events), to_count_image(events))
    np.testing.assert_array_equal(EventFrame()(events), to_event_frame(events))
    with pytest.raises(dataclasses.FrozenInstanceError):
        VoxelGrid(5).num_bins = 3  # type: ignore[misc]


# --- torch --------------------------------------------------------------------------------------


@pytest.mark.parametrize("num_bins", [1, 2, 5])
@pytest.mark.parametrize("normalize", [False, True])
def test_torch_equals_numpy(rng, num_bins, normalize):
    ev = random_events(rng, 800, 9, 11, 20_000)
    expected = to_voxel_grid(ev, num_bins, normalize)
    got = to_voxel_grid_torch(*torch_fields(ev), num_bins, 9, 11, normalize=normalize)
    assert got.dtype == torch.float32 and got.shape == (num_bins, 9, 11)
    np.testing.assert_allclose(got.numpy(), expected, atol=1e-5)


def test_torch_window_and_errors(rng):
    ev = random_events(rng, 200, 5, 6, 1000)
    expected = to_voxel_grid(ev, 4, False, t_start_us=-100, t_end_us=1500)
    got = to_voxel_grid_torch(
        *torch_fields(ev), 4, 5, 6, normalize=False, t_start_us=-100, t_end_us=1500
    )
    np.testing.assert_allclose(got.numpy(), expected, atol=1e-6)
    empty = torch.zeros(0, dtype=torch.long)
    with pytest.raises(EmptyWindowError):
        to_voxel_grid_torch(empty, empty, empty, empty, 3, 5, 6)
    assert to_voxel_grid_torch(empty, empty, empty, empty, 3, 5, 6, allow_empty=True).shape == (
        3,
        5,
        6,
    )
    x, y, t, p = torch_fields(ev)
    with pytest.raises(EventsError, match="inside the 5x5 sensor"):
        to_voxel_grid_torch(x, y, t, p, 3, 5, 5)
    with pytest.raises(ShapeError, match="one length"):
        to_voxel_grid_torch(x[:-1], y, t, p, 3, 5, 6)


def test_torch_batched_equals_per_sample(rng):
    parts = [random_events(rng, n, 7, 8, 5000) for n in (50, 300, 0, 120)]
    fields = [torch_fields(ev) for ev in parts]
    x, y, t, p = (torch.cat([f[i] for f in fields]) for i in range(4))
    batch = torch.cat([torch.full((len(ev),), i, dtype=torch.long) for i, ev in enumerate(parts)])
    order = torch.randperm(len(t), generator=torch.Generator().manual_seed(0))
    grids = to_voxel_grid_torch_batched(
        x[order], y[order], t[order], p[order], batch[order], len(parts), 5, 7, 8
    )
    assert grids.shape == (4, 5, 7, 8)
    for i, ev in enumerate(parts):
        expected = to_voxel_grid(ev, 5, allow_empty=True)
        np.testing.assert_allclose(grids[i].numpy(), expected, atol=1e-5)


def test_torch_float64_gradient_free_dtype(events):
    grid = to_voxel_grid_torch(*torch_fields(events), 3, 20, 30, dtype=torch.float64)
    assert grid.dtype == torch.float64


# --- tonic: agreement where the conventions coincide, and the known differences ------------------


def tonic_grid(structured: np.ndarray, num_bins: int, height: int, width: int) -> np.ndarray:
    tonic = pytest.importorskip("tonic")
    grid = tonic.transforms.ToVoxelGrid(sensor_size=(width, height, 2), n_time_bins=num_bins)
    return grid(structured)[:, 0]  # tonic returns (B, 1, H, W) float64


def test_tonic_scales_by_b_ours_by_b_minus_one(rng):
    """tonic's B bins use t* = B (t - t0)/(t1 - t0) and drop what falls past bin B - 1; that is
    exactly the first B bins of our grid with B + 1 bins (signed polarity)."""
    ev = random_events(rng, 1000, 10, 12, 30_000)
    theirs = tonic_grid(ev.to_structured("signed"), 5, 10, 12)
    ours_wider = to_voxel_grid(ev, 6, normalize=False)[:5]
    np.testing.assert_allclose(theirs, ours_wider, atol=1e-5)
    # With the same B the two differ (different time scaling, lost last half-bin).
    assert not np.allclose(theirs, to_voxel_grid(ev, 5, normalize=False), atol=1e-3)
    # tonic loses the weight of the last bin: its sum is smaller than the polarity sum.
    positive = Events(x=ev.x, y=ev.y, t=ev.t, p=np.ones(len(ev), np.int8), height=10, width=12)
    lost = len(ev) - tonic_grid(positive.to_structured("signed"), 5, 10, 12).sum()
    assert lost > 0


def test_tonic_counts_off_as_plus_one_with_binary_polarity(rng):
    ev = random_events(rng, 500, 6, 8, 10_000)
    theirs = tonic_grid(
        ev.to_structured("binary").astype([("x", "<u2"), ("y", "<u2"), ("t", "<i8"), ("p", "?")]),
        4,
        6,
        8,
    )
    all_on = Events(x=ev.x, y=ev.y, t=ev.t, p=np.ones(len(ev), np.int8), height=6, width=8)
    np.testing.assert_allclose(theirs, to_voxel_grid(all_on, 5, normalize=False)[:4], atol=1e-5)


# --- property tests ----------------------------------------------------------------------------


@st.composite
def event_streams(draw):
    n = draw(st.integers(1, 40))
    height, width = draw(st.integers(1, 5)), draw(st.integers(1, 5))
    xs = draw(st.lists(st.integers(0, width - 1), min_size=n, max_size=n))
    ys = draw(st.lists(st.integers(0, height - 1), min_size=n, max_size=n))
    ts = sorted(draw(st.lists(st.integers(0, 10_000), min_size=n, max_size=n)))
    ps = draw(st.lists(st.sampled_from([-1, 1]), min_size=n, max_size=n))
    return Events(x=xs, y=ys, t=ts, p=ps, height=height, width=width)


@settings(max_examples=60, deadline=None)
@given(ev=event_streams(), num_bins=st.integers(1, 6))
def test_property_sum_and_torch_agreement(ev, num_bins):
    grid = to_voxel_grid(ev, num_bins, normalize=False)
    assert np.all(np.isfinite(grid))
    assert grid.sum(dtype=np.float64) == pytest.approx(int(ev.p.sum()), abs=1e-4)
    np.testing.assert_allclose(grid, loop_reference(ev, num_bins), atol=1e-5)
    got = to_voxel_grid_torch(*torch_fields(ev), num_bins, ev.height, ev.width, normalize=True)
    np.testing.assert_allclose(got.numpy(), to_voxel_grid(ev, num_bins), atol=1e-4)


# --- real data ----------------------------------------------------------------------------------


def test_real_aedat4_window(shared_data):
    aedat = pytest.importorskip("aedat", reason="the aedat package decodes AEDAT4")
    path = shared_data / "real-events" / "sample.aedat4"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    decoder = aedat.Decoder(str(path))
    streams = decoder.id_to_stream()
    size = next(s for s in streams.values() if s["type"] == "events")
    packets = [packet["events"] for packet in decoder if "events" in packet]
    raw = np.concatenate(packets)
    order = np.argsort(raw["t"], kind="stable")
    raw = raw[order]
    ev = Events(
        x=raw["x"],
        y=raw["y"],
        t=raw["t"].astype(np.int64),
        p=raw["on"].astype(np.uint8),
        height=size["height"],
        width=size["width"],
    )
    assert len(ev) == 111_954
    window = ev.window(ev.t_start_us + 100_000, ev.t_start_us + 150_000, allow_empty=False)
    raw_grid = to_voxel_grid(window, 5, normalize=False)
    assert raw_grid.shape == (5, 240, 320)
    assert raw_grid.sum(dtype=np.float64) == pytest.approx(int(window.p.sum()), abs=1e-2)
    grid = to_voxel_grid(window, 5)
    assert np.all(np.isfinite(grid))
    cells = grid[grid != 0].astype(np.float64)
    assert cells.size > 1000
    assert abs(cells.mean()) < 1e-4 and cells.std() == pytest.approx(1.0, abs=1e-4)


def test_binary_polarity_arrays_mean_off(events):
    binary = (events.p > 0).astype(np.uint8)
    expected = to_voxel_grid(events, 4)
    got = voxel_grid_from_arrays(events.x, events.y, events.t, binary, 4, 20, 30)
    np.testing.assert_array_equal(got, expected)
    x, y, t, _ = torch_fields(events)
    got_t = to_voxel_grid_torch(x, y, t, torch.from_numpy(binary), 4, 20, 30)
    np.testing.assert_allclose(got_t.numpy(), expected, atol=1e-5)


def test_torch_unsorted_input_gives_the_sorted_grid(events):
    order = np.random.default_rng(5).permutation(len(events))
    x, y, t, p = (f[torch.from_numpy(order)] for f in torch_fields(events))
    got = to_voxel_grid_torch(x, y, t, p, 5, 20, 30)
    np.testing.assert_allclose(got.numpy(), to_voxel_grid(events, 5), atol=1e-5)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_torch_on_cuda_equals_numpy(events):
    fields = [f.cuda() for f in torch_fields(events)]
    got = to_voxel_grid_torch(*fields, 5, 20, 30)
    assert got.device.type == "cuda"
    np.testing.assert_allclose(got.cpu().numpy(), to_voxel_grid(events, 5), atol=1e-5)
    batch = torch.zeros(len(events), dtype=torch.long, device="cuda")
    grids = to_voxel_grid_torch_batched(*fields, batch, 2, 5, 20, 30)
    np.testing.assert_allclose(grids[0].cpu().numpy(), to_voxel_grid(events, 5), atol=1e-5)
    assert not grids[1].any()
