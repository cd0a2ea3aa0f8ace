"""Tests of the event-based refinement of a right disparity (evstereo.apps.refine)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.apps import refine_right_disparity
from evstereo.apps.refine import event_count_image, gradient_magnitude_image
from evstereo.errors import ShapeError
from evstereo.events import Events


def _texture(rng: np.random.Generator, height: int, width: int, sigma: float = 1.5) -> np.ndarray:
    noise = rng.random((height, width)).astype(np.float32)
    tex = cv2.GaussianBlur(noise, (0, 0), sigma)
    return (tex - tex.min()) / (tex.max() - tex.min() + 1e-9)


def _right_view(left: np.ndarray, d_right: np.ndarray) -> np.ndarray:
    """R(y, x) = L(y, x + D^r(y, x)), linear interpolation (columns clipped)."""
    h, w = left.shape
    xs = np.clip(np.arange(w)[None, :] + d_right, 0, w - 1).astype(np.float32)
    ys = np.broadcast_to(np.arange(h, dtype=np.float32)[:, None], (h, w))
    return cv2.remap(left, xs, np.ascontiguousarray(ys), cv2.INTER_LINEAR)


def _events_from_edges(right: np.ndarray, per_unit: float = 6.0) -> Events:
    """Events where the right image has edges: ``round(per_unit |∇R|)`` per pixel."""
    counts = np.rint(per_unit * gradient_magnitude_image(right)).astype(np.int64)
    ys, xs = np.nonzero(counts)
    reps = counts[ys, xs]
    y, x = np.repeat(ys, reps), np.repeat(xs, reps)
    t = np.arange(len(x), dtype=np.int64)
    return Events(x=x, y=y, t=t, p=np.ones(len(x), np.int8), height=right.shape[0],
                  width=right.shape[1])  # fmt: skip


def _scene(rng: np.random.Generator, height: int = 48, width: int = 72):
    """A background at disparity 2 and a box (its own texture) at disparity 8, right view."""
    background = _texture(rng, height, width)
    box = 0.3 + 0.7 * _texture(rng, height, width, sigma=1.0)
    d_right = np.full((height, width), 2.0, np.float32)
    d_right[12:36, 24:48] = 8.0
    left = background.copy()
    # the box seen in the left view sits 8 px right of its right-view place
    left[12:36, 32:56] = box[12:36, 32:56]
    right = _right_view(left, d_right)
    return left, right, d_right


def test_event_count_image_counts_each_pixel():
    ev = Events(x=[1, 1, 3], y=[0, 0, 2], t=[0, 1, 2], p=[1, -1, 1], height=3, width=4)
    counts = event_count_image(ev)
    assert counts.shape == (3, 4) and counts.dtype == np.float32
    assert counts[0, 1] == 2 and counts[2, 3] == 1 and counts.sum() == 3


def test_refinement_repairs_a_fattened_foreground(rng):
    """The network's typical error at object borders: the foreground's disparity spills 5 px
    into the background around the box. The refinement recovers most event pixels there."""
    left, right, d_true = _scene(rng)
    events = _events_from_edges(right)
    prior = d_true.copy()
    prior[7:41, 19:53] = 8.0  # fattened by 5 px on every side
    refined = refine_right_disparity(prior, events, left, window_px=11)
    fired = event_count_image(events) > 0
    spill = fired & (np.abs(prior - d_true) > 0)
    spill[:, :4] = spill[:, -12:] = False  # columns whose partners leave the image
    err_prior = np.abs(prior - d_true)[spill].mean()
    err_refined = np.abs(refined - d_true)[spill].mean()
    assert err_prior == pytest.approx(6.0)
    assert err_refined < 0.35 * err_prior
    inside = fired.copy()
    inside[:, :4] = inside[:, -12:] = False
    assert np.mean(np.abs(refined - d_true)[inside] < 0.5) > 0.8


def test_pixels_without_events_keep_the_prior_and_nan_stays(rng):
    left, right, d_true = _scene(rng)
    events = _events_from_edges(right)
    keep = events.x < 30  # events only in the left part of the sensor
    ev = Events(x=events.x[keep], y=events.y[keep], t=events.t[keep], p=events.p[keep],
                height=events.height, width=events.width)  # fmt: skip
    prior = d_true + 0.37
    prior[0, :] = np.nan
    refined = refine_right_disparity(prior, ev, left, window_px=9)
    assert refined.dtype == np.float32 and refined.shape == prior.shape
    assert np.isnan(refined[0]).all() and np.isfinite(refined[1:]).all()
    far = np.s_[1:, 45:]  # no event within the window's reach
    np.testing.assert_array_equal(refined[far], prior[far].astype(np.float32))
    near = event_count_image(ev)[1:] > 0
    assert np.all(refined[1:][near] == np.round(refined[1:][near]))  # integer picks


@settings(max_examples=25, deadline=None)
@given(d=st.integers(0, 8), offset=st.integers(-3, 3), seed=st.integers(0, 2**16))
def test_constant_shift_is_recovered(d, offset, seed):
    rng = np.random.default_rng(seed)
    left = _texture(rng, 32, 64)
    d_true = np.full(left.shape, float(d), np.float32)
    events = _events_from_edges(_right_view(left, d_true))
    refined = refine_right_disparity(d_true + offset, events, left, window_px=11)
    fired = event_count_image(events) > 0
    fired[:, left.shape[1] - d - 6 :] = False  # partners near or past the left image's edge
    assert np.mean(refined[fired] == d) > 0.9


def test_uint8_and_float_images_give_the_same_refinement(rng):
    left, right, d_true = _scene(rng)
    events = _events_from_edges(right)
    as_float = refine_right_disparity(d_true + 2, events, np.round(left * 255) / 255)
    as_uint8 = refine_right_disparity(d_true + 2, events, np.round(left * 255).astype(np.uint8))
    np.testing.assert_array_equal(as_float, as_uint8)


def test_no_events_or_no_valid_prior_return_the_prior():
    empty = Events(x=[], y=[], t=[], p=[], height=4, width=5)
    prior = np.full((4, 5), 1.5, np.float32)
    np.testing.assert_array_equal(refine_right_disparity(prior, empty, np.zeros((4, 5))), prior)
    ev = Events(x=[1], y=[1], t=[0], p=[1], height=4, width=5)
    nan = np.full((4, 5), np.nan, np.float32)
    assert np.isnan(refine_right_disparity(nan, ev, np.zeros((4, 5)), window_px=3)).all()


def test_errors():
    ev = Events(x=[1], y=[1], t=[0], p=[1], height=4, width=5)
    prior, image = np.zeros((4, 5)), np.zeros((4, 5, 3))
    with pytest.raises(ShapeError, match="disparity_right must be on the events' 4x5 grid"):
        refine_right_disparity(np.zeros((4, 6)), ev, image)
    with pytest.raises(ShapeError, match="left_image is 5x5 but the events are on a 4x5"):
        refine_right_disparity(prior, ev, np.zeros((5, 5)))
    with pytest.raises(ShapeError, match=r"left_image must be \(H, W\) or \(H, W, 3\)"):
        refine_right_disparity(prior, ev, np.zeros((4, 5, 4)))
    with pytest.raises(ValueError, match="window_px must be a positive odd number, got 4"):
        refine_right_disparity(prior, ev, image, window_px=4)
    with pytest.raises(ValueError, match="prior_weight must be >= 0"):
        refine_right_disparity(prior, ev, image, prior_weight=-0.1)
    with pytest.raises(ValueError, match="prior_cap_px > 0"):
        refine_right_disparity(prior, ev, image, prior_cap_px=0.0)


def _middlebury_case(root):
    """A Middlebury scene as an intensity–event pair: the real right image moving 3 px along a
    diagonal trajectory centred on its rectified pose, simulated into events, and the real left
    image blurred by the same motion; the right-view ground truth (``value / 4``)."""
    from evstereo.sim import EventSimulator

    left = cv2.imread(str(root / "im2.png"))[..., ::-1].astype(np.float32) / 255.0
    right = cv2.imread(str(root / "im6.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0
    d_true = cv2.imread(str(root / "disp6.png"), cv2.IMREAD_UNCHANGED).astype(np.float32) / 4.0
    d_true[d_true == 0] = np.nan
    h, w = right.shape

    def moved(image, s):
        m = np.float32([[1, 0, s], [0, 1, 0.5 * s]])
        return cv2.warpAffine(image, m, (image.shape[1], image.shape[0]),
                              borderMode=cv2.BORDER_REFLECT)  # fmt: skip

    shifts = 3.0 * (0.5 - np.arange(25) / 24)
    frames = np.clip(np.stack([moved(right, s) for s in shifts]), 0.0, 1.0)
    blurred = np.mean([moved(left, s) for s in shifts], axis=0)
    sim = EventSimulator.from_preset("clean", h, w, seed=0)
    events = sim.simulate(frames, np.arange(25, dtype=np.int64) * 1000)
    return events, blurred, d_true


@pytest.mark.parametrize("scene", ["middlebury2003-cones", "middlebury2003-teddy"])
def test_real_images_biased_prior_is_pulled_to_the_events(shared_data, scene):
    """Real images: a prior 3 px off everywhere (no event pixel within a pixel of the truth)
    ends with more than 40 % of its event pixels within a pixel, and a lower mean error, with a
    21 px window (the default's 45 px, chosen on blur-heavy synthetic scenes, puts 39 % of
    teddy's pixels there: a larger window is less precise at these scenes' borders)."""
    events, blurred, d_true = _middlebury_case(shared_data / "stereo" / scene)
    prior = d_true + 3.0
    refined = refine_right_disparity(prior, events, blurred, window_px=21)
    fired = (event_count_image(events) > 0) & np.isfinite(d_true)
    fired[:, :60] = False  # the left border: partners outside the left image
    err_prior, err = np.abs(prior - d_true)[fired], np.abs(refined - d_true)[fired]
    assert np.mean(err_prior < 1) == 0.0
    assert np.mean(err < 1) > 0.4
    assert err.mean() < err_prior.mean()
