"""An event camera on the left: rectified with the physical roles, both views mirrored."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from evstereo.cli import main
from evstereo.errors import CalibrationError, ShapeError
from evstereo.events import Events
from evstereo.events.io import write as write_events
from evstereo.rig import (
    event_forward_map,
    image_backward_map,
    read_rig,
    rectify_image,
    rectify_pair,
)
from evstereo.rig.checks import check_rectification

SIZE = (120, 160)


@pytest.fixture
def dsec(shared_data):
    return read_rig(shared_data / "calibration" / "dsec_cam_to_cam.yaml")


@pytest.mark.parametrize("intensity", ["cam1", "cam2"])
def test_dsec_event_camera_on_the_left_rows_agree_and_disparity_is_fb_over_z(dsec, intensity):
    # cam0 (events) is left of both RGB cameras: 4.4 cm from cam1, 55 cm from cam2
    with pytest.raises(CalibrationError, match=r"pass swap=True .*evstereo rectify --swap"):
        rectify_pair(dsec, intensity, "cam0", size=SIZE)
    rect = rectify_pair(dsec, intensity, "cam0", size=SIZE, swap=True)
    assert rect.mirrored and rect.K[0, 0] < 0 < rect.focal_px
    assert (rect.left.name, rect.right.name) == (intensity, "cam0")
    check = check_rectification(dsec, rect, n=4000, depth_m=(3.0, 50.0))
    assert check.points > 500
    assert check.row_max_px < 1e-6 and check.disparity_max_px < 1e-6
    assert check.disparity_px.min() > 0  # x_r = x_l - d with d > 0 on the mirrored pair
    np.testing.assert_allclose(rect.P2[0, 3], -rect.focal_px * rect.baseline)


def test_dsec_mirrored_views_are_the_physical_views_mirrored(dsec):
    rect = rectify_pair(dsec, "cam2", "cam0", size=SIZE, swap=True)
    physical = rectify_pair(dsec, "cam0", "cam2", size=SIZE)  # event camera as left view
    assert not physical.mirrored
    assert rect.focal_px == pytest.approx(physical.focal_px)
    events_mirrored = event_forward_map(rect, "right").xy
    events_physical = event_forward_map(physical, "left").xy
    np.testing.assert_allclose(
        events_mirrored[..., 0], SIZE[1] - 1 - events_physical[..., 0], atol=1e-4
    )
    np.testing.assert_allclose(events_mirrored[..., 1], events_physical[..., 1], atol=1e-4)
    image_mirrored = image_backward_map(rect, "left")
    image_physical = image_backward_map(physical, "right")
    np.testing.assert_allclose(image_mirrored, image_physical[:, ::-1], atol=2e-3)
    raw = np.random.default_rng(0).uniform(0, 1, dsec.camera("cam2").size).astype(np.float32)
    left = rectify_image(raw, rect, "left")
    np.testing.assert_allclose(
        rect.unmirror(left), rectify_image(raw, physical, "right"), atol=2e-3
    )


def test_unmirror_flips_columns_only_when_mirrored(dsec):
    rect = rectify_pair(dsec, "cam2", "cam0", size=SIZE, swap=True)
    disparity = np.arange(SIZE[0] * SIZE[1], dtype=np.float32).reshape(SIZE)
    np.testing.assert_array_equal(rect.unmirror(disparity), disparity[:, ::-1])
    image = np.zeros((*SIZE, 3))
    image[:, 0] = 1
    assert rect.unmirror(image, axis=1)[:, -1].all()
    plain = rectify_pair(dsec, "cam1", "cam3", size=SIZE)
    assert plain.unmirror(disparity) is disparity
    with pytest.raises(ShapeError, match="160 columns"):
        rect.unmirror(np.zeros((120, 100)))


def test_swap_for_a_rig_already_in_order_is_refused(dsec):
    with pytest.raises(CalibrationError, match=r"already right of 'cam1'.*drop swap"):
        rectify_pair(dsec, "cam1", "cam3", swap=True)


def _npz_rig(path, T_x: float) -> None:
    np.savez(
        path,
        K1=np.array([[150.0, 0, 80], [0, 150.0, 60], [0, 0, 1]]),
        D1=np.array([-0.1, 0.01, 0, 0]),
        K2=np.array([[60.0, 0, 40], [0, 60.0, 30], [0, 0, 1]]),
        D2=np.zeros(4),
        R=cv2.Rodrigues(np.array([0.0, 0.02, 0.0]))[0],
        T=np.array([T_x, 0, 0]),
        image_size1=[160, 120],
        image_size2=[80, 60],
    )


def test_cli_swap_and_sizes_in_hxw(tmp_path, rng, capsys):
    _npz_rig(tmp_path / "swapped.npz", 0.1)  # the event camera 10 cm left of the frame camera
    cv2.imwrite(str(tmp_path / "left.png"), rng.integers(0, 255, (120, 160, 3), dtype=np.uint8))
    n = 300
    ev = Events(
        x=rng.integers(0, 80, n),
        y=rng.integers(0, 60, n),
        t=np.arange(n) * 100,
        p=rng.choice([-1, 1], n),
        height=60,
        width=80,
    )
    write_events(ev, tmp_path / "events.h5")
    args = ["rectify", "--calib", str(tmp_path / "swapped.npz"), "--left"]
    args += [str(tmp_path / "left.png"), "--events", str(tmp_path / "events.h5")]
    args += ["--size", "48x64"]
    assert main([*args, "--out", str(tmp_path / "refused")]) == 2
    err = capsys.readouterr().err
    assert "--swap" in err and "DESIGN" not in err and len(err.strip().splitlines()) == 1
    assert main([*args, "--out", str(tmp_path / "out"), "--swap"]) == 0
    line = capsys.readouterr().out
    assert "left (HxW 120x160) and right (HxW 60x80) to HxW 48x64, both views mirrored" in line
    summary = json.loads((tmp_path / "out" / "rectification.json").read_text())
    assert summary["mirrored"] is True and (summary["height"], summary["width"]) == (48, 64)
    assert summary["K"][0][0] < 0 and summary["focal_px"] > 0
    assert cv2.imread(str(tmp_path / "out" / "left_rectified.png")).shape == (48, 64, 3)


def test_mirrored_q_reprojects_to_the_intensity_cameras_rectified_frame(dsec):
    from evstereo.rig import rectify_points
    from evstereo.rig.checks import project_points

    rect = rectify_pair(dsec, "cam2", "cam0", size=SIZE, swap=True)
    pair = dsec.pair("cam2", "cam0")
    X = np.array([[0.3, -0.2, 8.0], [-1.0, 0.5, 15.0], [0.0, 0.0, 4.0]])  # cam2's frame, m
    left = rectify_points(project_points(pair.left, X), rect, "left")
    right = rectify_points(project_points(pair.right, X @ pair.R.T + pair.T), rect, "right")
    d = left[:, 0] - right[:, 0]
    assert np.all(d > 0)
    homog = np.column_stack([left, d, np.ones(len(d))]) @ rect.Q.T
    np.testing.assert_allclose(homog[:, :3] / homog[:, 3:], X @ rect.R1.T, rtol=1e-6, atol=1e-6)
