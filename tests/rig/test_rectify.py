"""Rectification of two different cameras: rows agree, disparity = f B / Z, maps, events."""

from __future__ import annotations

import cv2
import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import CalibrationError, FormatError, ShapeError
from evstereo.events import Events
from evstereo.rig import (
    CameraModel,
    Rig,
    event_forward_map,
    image_backward_map,
    read_dsec_rectify_map,
    read_rig,
    rectify_events,
    rectify_image,
    rectify_pair,
    rectify_points,
)
from evstereo.rig.calibration import make_transform
from evstereo.rig.checks import check_rectification


def synthetic_rig(fisheye_right: bool = False) -> Rig:
    """A 320x240 frame camera with strong radtan distortion and a 160x120 wider event camera
    (radtan or equidistant), rotated a few degrees, 12 cm to the right."""
    left = CameraModel(
        "frame",
        320,
        240,
        [[300.0, 0, 158], [0, 302.0, 121], [0, 0, 1]],
        "radtan",
        [-0.28, 0.09, 0.001, -0.0015, -0.01],
    )
    if fisheye_right:
        right = CameraModel(
            "event",
            160,
            120,
            [[110.0, 0, 81], [0, 110.5, 59], [0, 0, 1]],
            "equidistant",
            [0.05, -0.01, 0.002, 0.0],
        )
    else:
        right = CameraModel(
            "event",
            160,
            120,
            [[120.0, 0, 81], [0, 120.5, 59], [0, 0, 1]],
            "radtan",
            [-0.15, 0.03, -0.001, 0.002],
        )
    R = cv2.Rodrigues(np.array([0.02, -0.04, 0.015]))[0]
    T = np.array([-0.12, 0.004, -0.006])
    return Rig(
        {"frame": left, "event": right},
        {("event", "frame"): make_transform(R, T)},
        default_pair=("frame", "event"),
    )


def row_and_disparity_errors(rig: Rig, rect, n: int = 3000, seed: int = 0, depth=(1.0, 20.0)):
    """Max row disagreement and max |d - f B / Z| over random 3-D points seen by both cameras."""
    check = check_rectification(rig, rect, n=n, seed=seed, depth_m=depth)
    return check.points, check.row_max_px, check.disparity_max_px, check.disparity_px


@pytest.mark.parametrize("fisheye", [False, True])
@pytest.mark.parametrize("alpha", [0.0, 1.0])
def test_synthetic_rig_rows_agree_and_disparity_is_fb_over_z(fisheye, alpha):
    rig = synthetic_rig(fisheye)
    rect = rectify_pair(rig, size=(144, 192), alpha=alpha)
    assert rect.size == (144, 192)
    assert rect.baseline == pytest.approx(np.linalg.norm([-0.12, 0.004, -0.006]))
    n, rows, disp, d = row_and_disparity_errors(rig, rect)
    assert n > 300
    assert rows < 0.1
    assert disp < 0.1
    assert np.all(d > 0)  # right camera to the right: d = x_l - x_r >= 0
    np.testing.assert_allclose(rect.P2[0, 3], -rect.focal_px * rect.baseline)
    assert rect.Q[3, 2] == pytest.approx(1 / rect.baseline)


def test_alpha_zero_has_no_invalid_pixels_alpha_one_keeps_the_sources():
    rig = synthetic_rig()
    for alpha in (0.0, 1.0):
        rect = rectify_pair(rig, size=(120, 160), alpha=alpha)
        for side, cam in (("left", rig.camera("frame")), ("right", rig.camera("event"))):
            m = image_backward_map(rect, side)
            assert m.shape == (120, 160, 2) and m.dtype == np.float32
            inside = (
                (m[..., 0] >= -0.5)
                & (m[..., 0] <= cam.width - 0.5)
                & (m[..., 1] >= -0.5)
                & (m[..., 1] <= cam.height - 0.5)
            )
            if alpha == 0.0:
                assert inside.mean() > 0.999
            else:
                assert inside.mean() < 0.95  # black borders: the whole source fits in
    with pytest.raises(ValueError, match="alpha"):
        rectify_pair(rig, alpha=1.5)


def test_backward_and_forward_maps_are_inverse():
    rig = synthetic_rig()
    rect = rectify_pair(rig, size=(120, 160))
    forward = event_forward_map(rect, "right")
    assert forward.xy.shape == (120, 160, 2) and forward.raw_size == (120, 160)
    backward = image_backward_map(rect, "right")
    # rectified pixel -> raw (backward) -> rectified (forward by interpolation of the LUT)
    ys, xs = np.mgrid[10:110:7, 10:150:7]
    raw = backward[ys, xs]
    back = rectify_points(raw.reshape(-1, 2), rect, "right").reshape(raw.shape)
    np.testing.assert_allclose(back[..., 0], xs, atol=1e-3)
    np.testing.assert_allclose(back[..., 1], ys, atol=1e-3)


def test_rectify_image_moves_a_dot_where_the_points_go():
    rig = synthetic_rig()
    rect = rectify_pair(rig, size=(120, 160))
    image = np.zeros((240, 320), np.float32)
    cv2.circle(image, (200, 80), 3, 1.0, -1)
    out = rectify_image(image, rect, "left")
    assert out.shape == (120, 160) and out.dtype == np.float32
    ys, xs = np.nonzero(out > 0.5)
    expected = rectify_points(np.array([[200.0, 80.0]]), rect, "left")[0]
    assert abs(xs.mean() - expected[0]) < 0.5 and abs(ys.mean() - expected[1]) < 0.5
    with pytest.raises(ShapeError, match="must be 240x320"):
        rectify_image(np.zeros((10, 10)), rect, "left")


def test_rectify_events_rounds_drops_and_keeps_subpixel(rng):
    rig = synthetic_rig()
    rect = rectify_pair(rig, size=(60, 80))
    n = 2000
    ev = Events(
        x=rng.integers(0, 160, n),
        y=rng.integers(0, 120, n),
        t=np.arange(n) * 10,
        p=rng.choice([-1, 1], n),
        height=120,
        width=160,
    )
    sub = rectify_events(ev, rect, subpixel=True)
    whole = rectify_events(ev, rect)
    np.testing.assert_array_equal(sub.index, whole.index)
    assert sub.x.dtype == np.float32 and not np.all(sub.x == np.round(sub.x))
    np.testing.assert_array_equal(whole.x, np.rint(sub.x))
    expected = rectify_points(np.stack([ev.x, ev.y], 1)[sub.index].astype(float), rect, "right")
    np.testing.assert_allclose(sub.x, expected[:, 0], atol=1e-3)
    dropped = np.setdiff1d(np.arange(n), sub.index)
    assert dropped.size > 0
    lost = rectify_points(np.stack([ev.x, ev.y], 1)[dropped].astype(float), rect, "right")
    assert np.all(
        (np.rint(lost[:, 0]) < 0)
        | (np.rint(lost[:, 0]) >= 80)
        | (np.rint(lost[:, 1]) < 0)
        | (np.rint(lost[:, 1]) >= 60)
    )
    out = whole.to_events()
    assert (out.height, out.width) == (60, 80) and np.all(np.diff(out.t) >= 0)
    np.testing.assert_array_equal(out.t, ev.t[whole.index])
    with pytest.raises(ShapeError, match="sensor"):
        rectify_events(Events.empty(10, 10), rect)


def test_dsec_rectify_map_file(tmp_path, rng):
    xy = np.stack(np.meshgrid(np.arange(640.0), np.arange(480.0)), -1).astype(np.float32) + 0.75
    path = tmp_path / "rectify_map.h5"
    with h5py.File(path, "w") as f:
        f["rectify_map"] = xy
    forward = read_dsec_rectify_map(path)
    assert forward.raw_size == (480, 640)
    ev = Events(x=[0, 639, 5], y=[0, 479, 7], t=[1, 2, 3], p=[1, -1, 1], height=480, width=640)
    out = rectify_events(ev, forward, subpixel=True)
    np.testing.assert_allclose(out.x, [0.75, 5.75])  # the last column moves out of the frame
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = np.zeros(3)
    with pytest.raises(FormatError, match="no 'rectify_map'"):
        read_dsec_rectify_map(tmp_path / "other.h5")


def test_refuses_vertical_and_swapped_pairs():
    rig = synthetic_rig()
    cams = dict(rig.cameras)
    vertical = Rig(cams, {("event", "frame"): make_transform(np.eye(3), [0.0, -0.1, 0.0])})
    with pytest.raises(CalibrationError, match="vertically"):
        rectify_pair(vertical, "frame", "event")
    with pytest.raises(CalibrationError, match="is left of"):
        rectify_pair(rig, "event", "frame")


@settings(max_examples=12, deadline=None)
@given(
    st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3),
    st.floats(0.05, 0.6),
    st.floats(-0.3, 0.0),
)
def test_rows_agree_for_random_rigs(rotvec, baseline, k1):
    left = CameraModel(
        "l", 200, 150, [[180.0, 0, 100], [0, 180.0, 75], [0, 0, 1]], "radtan", [k1, 0.0, 0.0, 0.0]
    )
    right = CameraModel(
        "r", 120, 90, [[100.0, 0, 60], [0, 100.0, 45], [0, 0, 1]], "radtan", [-0.1, 0.01, 0.0, 0.0]
    )
    rig = Rig(
        {"l": left, "r": right},
        {("r", "l"): make_transform(cv2.Rodrigues(np.array(rotvec))[0], [-baseline, 0.01, 0.0])},
        default_pair=("l", "r"),
    )
    rect = rectify_pair(rig, size=(90, 120))
    n, rows, disp, _ = row_and_disparity_errors(rig, rect, n=800)
    if n:
        assert rows < 0.1 and disp < 0.1


def test_dsec_cam1_cam3_rectified_rows_agree(shared_data):
    rig = read_rig(shared_data / "calibration" / "dsec_cam_to_cam.yaml")
    rect = rectify_pair(rig, size=(480, 640))
    n, rows, disp, d = row_and_disparity_errors(rig, rect, depth=(3.0, 50.0))
    assert n > 500
    assert rows < 0.1 and disp < 0.1
    assert np.all(d > 0)
    assert rect.baseline == pytest.approx(0.5554, abs=1e-3)
    # DSEC's own rectified event camera has f = 583.3 at HxW 480x640; ours crops to the overlap
    assert 450 < rect.focal_px < 800
