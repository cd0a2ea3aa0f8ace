"""Event alignment: identity, shifts, left->right disparity conversion, disparity files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.apps import (
    align_events,
    align_events_from_left_disparity,
    consistent_right_disparity,
    fatten_foreground,
    gather_events_to_left,
    gather_events_to_left_subpixel,
    left_to_right_disparity,
    load_disparity,
)
from evstereo.errors import ConfigError, FormatError, ShapeError
from evstereo.events import Events


def test_zero_disparity_is_identity(events):
    out = align_events(events, np.zeros(events.sensor_size))
    assert_same(out, events)


def assert_same(a: Events, b: Events) -> None:
    assert a.sensor_size == b.sensor_size
    for name in ("x", "y", "t", "p"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@settings(max_examples=25, deadline=None)
@given(d=st.integers(0, 12), seed=st.integers(0, 1000))
def test_constant_disparity_shifts(d, seed):
    rng = np.random.default_rng(seed)
    n, H, W = 200, 5, 16
    ev = Events(x=rng.integers(0, W, n), y=rng.integers(0, H, n),
                t=np.sort(rng.integers(0, 1000, n)), p=rng.choice(np.array([-1, 1]), n),
                height=H, width=W)  # fmt: skip
    out = align_events(ev, np.full((H, W), float(d)))
    keep = ev.x.astype(int) + d < W
    np.testing.assert_array_equal(out.x, ev.x[keep] + d)
    np.testing.assert_array_equal(out.y, ev.y[keep])
    np.testing.assert_array_equal(out.t, ev.t[keep])
    np.testing.assert_array_equal(out.p, ev.p[keep])


def test_invalid_disparity_drops_events():
    ev = Events(x=[0, 1, 2], y=[0, 0, 0], t=[0, 1, 2], p=[1, 1, -1], height=1, width=4)
    out = align_events(ev, np.array([[1.0, np.nan, 0.6, 0.0]]))
    assert out.x.tolist() == [1, 3] and out.t.tolist() == [0, 2]


def test_left_to_right_hand_case():
    # background at d = 1, a foreground block at d = 3 on left columns 4..6
    d_left = np.array([[1, 1, 1, 1, 3, 3, 3, 1, 1, 1]], dtype=float)
    # x_r = x_l - d: 1->0, 2->1, 3->2; foreground 4,5,6 -> 1,2,3 (wins over background at 1, 2);
    # 7->6, 8->7, 9->8; right columns 4, 5 (seen only by the right camera) and 9 are holes
    nan = np.nan
    expected = [[1, 3, 3, 3, nan, nan, 1, 1, 1, nan]]
    np.testing.assert_array_equal(left_to_right_disparity(d_left, fill="none"), expected)
    filled = left_to_right_disparity(d_left)
    np.testing.assert_array_equal(filled, [[1, 3, 3, 3, 1, 1, 1, 1, 1, 1]])
    assert filled.dtype == np.float32


def test_left_to_right_nan_rows_and_subpixel():
    d_left = np.array([[np.nan, np.nan, np.nan], [0.4, 0.6, 0.5]])
    out = left_to_right_disparity(d_left)
    assert np.isnan(out[0]).all()
    # 0 - 0.4 -> 0 (round(-0.4) = 0), 1 - 0.6 -> 0 (0.6 wins), 2 - 0.5 -> 2 (halves go right)
    np.testing.assert_allclose(out[1, [0, 2]], [0.6, 0.5])
    assert out[1, 1] == pytest.approx(0.5)  # hole between: the smaller neighbour


def test_align_from_left_matches_conversion(rng):
    H, W = 4, 20
    d_left = np.full((H, W), 2.0)
    d_left[:, 8:12] = 5.0
    ev = Events(x=rng.integers(0, W, 100), y=rng.integers(0, H, 100),
                t=np.arange(100), p=np.ones(100, np.int8), height=H, width=W)  # fmt: skip
    a = align_events_from_left_disparity(ev, d_left)
    b = align_events(ev, left_to_right_disparity(d_left))
    assert_same(a, b)
    # a right pixel on the foreground goes to the foreground's left position
    d_right = left_to_right_disparity(d_left)
    assert d_right[0, 4] == 5.0 and d_right[0, 2] == 2.0


def test_errors(events):
    with pytest.raises(ShapeError, match="sensor's shape"):
        align_events(events, np.zeros((3, 3)))
    with pytest.raises(ShapeError, match="sensor shape"):
        align_events_from_left_disparity(events, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="fill must be one of"):
        left_to_right_disparity(np.zeros((2, 2)), fill="nearest")
    with pytest.raises(ShapeError, match="real"):
        left_to_right_disparity(np.zeros(4))


def test_load_disparity(tmp_path):
    from evstereo.viz import write_disparity_png

    d = np.array([[1.5, np.nan], [0.25, 30.0]], dtype=np.float32)
    np.save(tmp_path / "d.npy", d)
    np.testing.assert_array_equal(load_disparity(tmp_path / "d.npy"), d)
    write_disparity_png(tmp_path / "d.png", d)
    np.testing.assert_array_equal(load_disparity(tmp_path / "d.png"), d)
    with pytest.raises(FormatError, match="no disparity file"):
        load_disparity(tmp_path / "missing.npy")
    (tmp_path / "d.txt").write_text("1 2")
    with pytest.raises(FormatError, match=r"\.npy or a 16-bit \.png"):
        load_disparity(tmp_path / "d.txt")
    np.save(tmp_path / "bad.npy", np.zeros((2, 2, 2)))
    with pytest.raises(FormatError, match=r"\(H, W\)"):
        load_disparity(tmp_path / "bad.npy")


def test_consistent_right_disparity_hand_case():
    d_r = np.array([[1.0, 1.0, 0.5, 1.0, np.nan]])
    d_l = np.array([[9.0, 5.0, 1.0, 1.0, 1.0]])
    # x_r = 0 meets D^l = 5 (off by 4); 1 meets 1; 2 meets the mean of columns 2 and 3 (1,
    # off by 0.5); 3 looks at column 4 (1, off by 0); 4 has no disparity
    got = consistent_right_disparity(d_r, d_l, threshold_px=1.0)
    np.testing.assert_array_equal(got, np.array([[np.nan, 1.0, 0.5, 1.0, np.nan]], np.float32))
    assert got.dtype == np.float32
    tight = consistent_right_disparity(d_r, d_l, threshold_px=0.4)
    np.testing.assert_array_equal(tight, np.array([[np.nan, 1.0, np.nan, 1.0, np.nan]]))


def test_consistent_right_disparity_nan_neighbour_and_errors():
    # x_l = 1.25 between a finite column (1) and a NaN one (2): the nearest (finite) is used
    got = consistent_right_disparity(np.array([[0.0, 0.25, 0.0]]), np.array([[0.0, 0.25, np.nan]]))
    np.testing.assert_array_equal(got, np.array([[0.0, 0.25, np.nan]], np.float32))
    with pytest.raises(ShapeError, match="one shape"):
        consistent_right_disparity(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="threshold_px must be > 0"):
        consistent_right_disparity(np.zeros((2, 3)), np.zeros((2, 3)), threshold_px=0)


@settings(max_examples=40, deadline=None)
@given(
    d=st.floats(0, 6),
    width=st.integers(8, 24),
    seed=st.integers(0, 1000),
)
def test_consistent_pair_passes_and_shifted_pair_fails(d, width, seed):
    """A constant disparity agrees with itself wherever the partner is inside the image, and
    never with a D^l larger by 2 px."""
    rng = np.random.default_rng(seed)
    height = int(rng.integers(1, 5))
    d_r = np.full((height, width), d)
    got = consistent_right_disparity(d_r, np.full((height, width), d))
    inside = np.arange(width) + d <= width - 1
    assert np.array_equal(np.isfinite(got), np.broadcast_to(inside, (height, width)))
    assert np.isnan(consistent_right_disparity(d_r, d_r + 2.0)).all()


# --- pulling events to the left grid ---------------------------------------------------------


def test_gather_copies_a_stretched_pixel_and_skips_invisible_ones():
    from evstereo.apps import gather_events_to_left

    ev = Events(x=[0, 1, 0], y=[0, 0, 0], t=[0, 5, 7], p=[1, -1, 1], height=1, width=4)
    d_left = np.array([[0.0, 0.0, 1.0, 1.0]])  # left 1 and 2 both see right 1
    out = gather_events_to_left(ev, d_left)
    assert out.x.tolist() == [0, 1, 2, 0] and out.t.tolist() == [0, 5, 5, 7]
    assert out.p.tolist() == [1, -1, -1, 1]
    hidden = gather_events_to_left(ev, d_left, visible=np.array([[True, False, True, True]]))
    assert hidden.x.tolist() == [0, 2, 0]
    nan = gather_events_to_left(ev, np.array([[np.nan, 0.0, 0.0, 0.0]]))
    assert nan.x.tolist() == [1]


def test_gather_errors():
    from evstereo.apps import gather_events_to_left

    ev = Events(x=[0], y=[0], t=[0], p=[1], height=2, width=4)
    with pytest.raises(ShapeError, match=r"sensor shape \(H, W\) = \(2, 4\)"):
        gather_events_to_left(ev, np.zeros((4, 2)))
    with pytest.raises(ShapeError, match="visible must be"):
        gather_events_to_left(ev, np.zeros((2, 4)), visible=np.ones((1, 4), bool))


@settings(max_examples=30, deadline=None)
@given(
    d=st.integers(0, 5),
    seed=st.integers(0, 2**16),
)
def test_gather_with_a_constant_disparity_is_the_push(d, seed):
    """Where every pixel has one integer disparity, pulling and pushing give the same events."""
    from evstereo.apps import gather_events_to_left

    rng = np.random.default_rng(seed)
    n = 40
    ev = Events(x=rng.integers(0, 12, n), y=rng.integers(0, 3, n), t=np.sort(rng.integers(0, 99, n)),
                p=rng.choice([-1, 1], n), height=3, width=12)  # fmt: skip
    pulled = gather_events_to_left(ev, np.full((3, 12), float(d)))
    pushed = align_events(ev, np.full((3, 12), float(d)))
    for field in "xytp":
        np.testing.assert_array_equal(getattr(pulled, field), getattr(pushed, field))


def test_visible_in_right_finds_the_occluded_strip():
    from evstereo.apps import visible_in_right

    # background at 1 px, a near object at 3 px on columns 4-5 of the left view: the right
    # camera sees the background of left columns 2-3 behind the object (they map to right
    # columns 1-2, which show the object), and left column 0 falls off the sensor
    d_left = np.array([[1.0, 1.0, 1.0, 1.0, 3.0, 3.0, 1.0, 1.0]])
    visible = visible_in_right(d_left)
    assert visible.tolist() == [[False, True, False, False, True, True, True, True]]
    d_right = left_to_right_disparity(d_left, fill="none")
    assert visible_in_right(d_left, d_right).tolist() == visible.tolist()
    with pytest.raises(ShapeError, match="disparity_left's shape"):
        visible_in_right(d_left, np.zeros((2, 8)))


def test_subpixel_gather_splits_each_pixel_between_its_two_partners():
    ev = Events(x=[0, 1, 2], y=[0, 0, 0], t=[0, 5, 9], p=[1, -1, 1], height=1, width=4)
    d = np.array([[0.0, 0.25, 1.5, 9.0]])  # x_r = 0, 0.75, 0.5, off the sensor
    out, w = gather_events_to_left_subpixel(ev, d)
    got = sorted(zip(out.x.tolist(), out.t.tolist(), w.tolist(), strict=True))
    assert got == [(0, 0, 1.0), (1, 0, 0.25), (1, 5, 0.75), (2, 0, 0.5), (2, 5, 0.5)]
    assert np.all(np.diff(out.t) >= 0)
    # each left pixel's weights of one source event sum to its share; per pixel they sum to 1
    for x_l in (1, 2):
        assert w[out.x == x_l].sum() == pytest.approx(1.0)


def test_subpixel_gather_with_integer_disparity_is_the_nearest_gather(rng):
    H, W, n = 5, 9, 200
    ev = Events(x=rng.integers(0, W, n), y=rng.integers(0, H, n),
                t=np.sort(rng.integers(0, 1000, n)), p=rng.choice(np.array([-1, 1]), n),
                height=H, width=W)  # fmt: skip
    d = rng.integers(0, 4, (H, W)).astype(float)
    visible = rng.random((H, W)) > 0.3
    sub, w = gather_events_to_left_subpixel(ev, d, visible=visible)
    near = gather_events_to_left(ev, d, visible=visible)
    assert np.all(w == 1.0)
    key = lambda e: sorted(zip(e.x.tolist(), e.y.tolist(), e.t.tolist(), e.p.tolist(), strict=True))  # noqa: E731
    assert key(sub) == key(near)


def test_subpixel_gather_errors(events):
    with pytest.raises(ShapeError, match="sensor shape"):
        gather_events_to_left_subpixel(events, np.zeros((2, 2)))
    with pytest.raises(ShapeError, match="visible"):
        gather_events_to_left_subpixel(
            events, np.zeros(events.sensor_size), visible=np.ones((2, 2), bool)
        )


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 6),
    st.integers(1, 12),
    st.integers(0, 4),
    st.integers(0, 2**31 - 1),
)
def test_fatten_foreground_takes_the_row_maximum_and_keeps_nan(h, w, radius, seed):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0, 20, (h, w)).astype(np.float32)
    d[rng.random((h, w)) < 0.2] = np.nan
    fat = fatten_foreground(d, radius)
    assert fat.shape == d.shape and fat.dtype == np.float32
    assert np.array_equal(np.isnan(fat), np.isnan(d))
    for y in range(h):
        for x in range(w):
            if np.isnan(d[y, x]):
                continue
            window = d[y, max(0, x - radius) : x + radius + 1]
            assert fat[y, x] == np.nanmax(window)


def test_fatten_foreground_spreads_a_near_object_and_checks_its_input():
    d = np.full((2, 9), 3.0, np.float32)
    d[:, 4] = 10.0
    fat = fatten_foreground(d, 2)
    assert fat[0].tolist() == [3, 3, 10, 10, 10, 10, 10, 3, 3]
    assert np.array_equal(fatten_foreground(d, 0), d) and fatten_foreground(d, 0) is not d
    with pytest.raises(ShapeError, match="must be \\(H, W\\)"):
        fatten_foreground(d[0], 1)
    with pytest.raises(ConfigError, match="whole number >= 0"):
        fatten_foreground(d, -1)
    with pytest.raises(ConfigError, match="whole number >= 0"):
        fatten_foreground(d, 1.5)


def test_the_fattened_gather_fattens_both_maps_then_pulls(rng):
    from evstereo.apps import gather_events_to_left_fattened, visible_in_right
    from evstereo.testing import random_events

    events = random_events(rng, 500, 6, 20)
    d_left = np.full((6, 20), 2.0, np.float32)
    d_left[:, 8:12] = 5.0
    d_right = np.full((6, 20), 2.0, np.float32)
    d_right[:, 3:7] = 5.0
    got, weights = gather_events_to_left_fattened(events, d_left, d_right, radius_px=2)
    fat_l, fat_r = fatten_foreground(d_left, 2), fatten_foreground(d_right, 2)
    want, want_w = gather_events_to_left_subpixel(
        events, fat_l, visible=visible_in_right(fat_l, fat_r)
    )
    for field in "xytp":
        np.testing.assert_array_equal(getattr(got, field), getattr(want, field))
    np.testing.assert_array_equal(weights, want_w)
    plain, _ = gather_events_to_left_fattened(events, d_left, d_right, radius_px=0)
    assert len(plain) != len(got) or not np.array_equal(plain.x, got.x)
