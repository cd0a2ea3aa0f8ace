"""DSEC loader: the published layout, the cam1-cam3 geometry, exact ground-truth transfer, errors."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evstereo.data import collate
from evstereo.data.dsec import (
    DSEC,
    TEST_SEQUENCES,
    TRAIN_SEQUENCES,
    intensity_event_geometry,
    read_rectified_views,
    transfer_image_disparity,
)
from evstereo.data.layouts import _rectify_map, write_dsec_sequence
from evstereo.errors import ConfigError, FormatError
from evstereo.rig import read_dsec
from evstereo.rig.rectify import event_forward_map, rectify_points
from evstereo.viz.images import read_disparity_png


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    out = tmp_path_factory.mktemp("dsec")
    scene = write_dsec_sequence(out, "zurich_city_00_a", images=4, seed=1)
    return out, scene


@pytest.fixture(scope="module")
def geometry(root):
    path, scene = root
    return intensity_event_geometry(scene.calibration)


def test_official_split_lists():
    assert len(TRAIN_SEQUENCES) == 41 and len(set(TRAIN_SEQUENCES)) == 41
    assert len(TEST_SEQUENCES) == 12 and not set(TRAIN_SEQUENCES) & set(TEST_SEQUENCES)


def test_images_pairing_samples_and_keys(root):
    path, scene = root
    ds = DSEC(path, "train", num_bins=7)
    assert len(ds) == 2  # disparity at images 0 and 2 (10 Hz), both windows inside the events
    sample = ds[1]
    assert list(sample) == [
        "left",
        "left_blurred",
        "right_events",
        "right_voxel",
        "disparity_left",
        "t_us",
        "sequence",
        "frame_index",
    ]
    assert sample["left"].shape == (3, 48, 64) and sample["left"].dtype == torch.float32
    assert 0.0 <= float(sample["left"].min()) <= float(sample["left"].max()) <= 1.0
    assert torch.equal(sample["left"], sample["left_blurred"])
    assert sample["right_voxel"].shape == (7, 48, 64)
    assert sample["disparity_left"].shape == (1, 48, 64)
    assert sample["t_us"] == int(scene.image_t_us[2]) and sample["frame_index"] == 2
    events = sample["right_events"]
    assert events.sensor_size == (48, 64) and len(events) > 0
    assert events.t.min() >= sample["t_us"] - 50_000 and events.t.max() < sample["t_us"]
    batch = collate([ds[0], ds[1]])
    assert batch["left"].shape == (2, 3, 48, 64) and batch["t_us"].tolist() == [
        int(t) for t in scene.image_t_us[[0, 2]]
    ]


def test_without_ground_truth_every_image_is_a_sample(root):
    path, scene = root
    ds = DSEC(path, ["zurich_city_00_a"], with_ground_truth=False)
    assert len(ds) == 4
    assert "disparity_left" not in ds[3] and ds[3]["t_us"] == int(scene.image_t_us[3])
    raw = DSEC(path, "all", with_ground_truth=False, rectify=False)
    assert raw[0]["left"].shape == (3, 108, 144)  # the published camRect1 image, unchanged
    assert raw[0]["right_voxel"].shape == (15, 48, 64)


def test_events_pairing_uses_disparity_event_exactly(root):
    path, _ = root
    ds = DSEC(path, "train", left="events", num_bins=5)
    sample = ds[0]
    assert "left" not in sample and sample["left_voxel"].shape == (5, 48, 64)
    expected = read_disparity_png(path / "zurich_city_00_a" / "disparity" / "event" / "000000.png")
    assert np.array_equal(sample["disparity_left"][0].numpy(), expected, equal_nan=True)


def test_ground_truth_transfer_matches_the_plane(root, geometry):
    """D^l of the cam1-cam3 pair equals f B13 / Z of the plane z = Z (camRect1 frame)."""
    path, scene = root
    d = DSEC(path, "train")[0]["disparity_left"][0].numpy()
    rect = geometry.rectification
    H, W = rect.size
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float64)
    rays = np.stack([xs, ys, np.ones_like(xs)], -1) @ np.linalg.inv(rect.K).T
    z_new = scene.depth_m / (rays @ rect.R1)[..., 2]  # R1^T r, the ray in camRect1
    expected = rect.focal_px * rect.baseline / z_new
    valid = np.isfinite(d)
    assert valid.mean() > 0.9
    assert np.abs(d[valid] - expected[valid]).max() < 0.01


def test_composed_event_map_equals_the_direct_one(geometry):
    direct = event_forward_map(geometry.rectification, "right")
    assert geometry.event_map.raw_size == direct.raw_size == (48, 64)
    assert np.abs(geometry.event_map.xy - direct.xy).max() < 1e-3


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    x=st.floats(-3.0, 3.0),
    y=st.floats(-1.5, 1.5),
    z=st.floats(6.0, 60.0),
)
def test_a_point_lands_on_one_row_at_its_disparity(root, geometry, x, y, z):
    """A 3-D point seen by the published left image and the raw right event camera: same
    rectified row, and x_l - x_r = f B / Z in the new left frame."""
    _, scene = root
    rig = read_dsec(scene.calibration)
    rect1 = read_rectified_views(scene.calibration)["cam1"]
    X1 = np.array([x, y, z])  # cam1 frame
    Xr = rect1.R @ X1
    left_pub = (rect1.K @ (Xr / Xr[2]))[:2]  # pixel of the published camRect1 image
    T31 = rig.transform("cam3", "cam1")
    cam3 = rig.camera("cam3")
    right_raw, _ = cv2.projectPoints(
        X1.reshape(1, 3), cv2.Rodrigues(T31[:3, :3])[0], T31[:3, 3], cam3.K, cam3.distortion
    )
    rect = geometry.rectification
    left = rectify_points(left_pub.reshape(1, 2), rect, "left")[0]
    right = rectify_points(right_raw.reshape(1, 2), rect, "right")[0]
    depth = (rect.R1 @ Xr)[2]
    assert abs(left[1] - right[1]) < 1e-3
    assert abs((left[0] - right[0]) - rect.focal_px * rect.baseline / depth) < 1e-3


def test_transfer_rejects_a_wrong_size(geometry):
    with pytest.raises(FormatError, match="camRect1"):
        transfer_image_disparity(np.ones((5, 5)), geometry)


def test_errors(root, tmp_path):
    path, _ = root
    with pytest.raises(ConfigError, match="left must be one of"):
        DSEC(path, "train", left="lidar")
    with pytest.raises(ConfigError, match="rectify=True"):
        DSEC(path, "train", rectify=False)
    with pytest.raises(ConfigError, match="split must be"):
        DSEC(path, "val")
    with pytest.raises(FormatError, match="not under"):
        DSEC(path, ["zurich_city_99_z"])
    with pytest.raises(FormatError, match="no DSEC test sequence"):
        DSEC(path, "test")
    broken = tmp_path / "broken"
    shutil.copytree(path / "zurich_city_00_a", broken / "zurich_city_00_a")
    shutil.rmtree(broken / "zurich_city_00_a" / "disparity" / "image")
    with pytest.raises(FormatError, match="disparity/image"):
        DSEC(broken, "train")
    (broken / "zurich_city_00_a" / "calibration" / "cam_to_cam.yaml").unlink()
    with pytest.raises(FormatError, match="calibration"):
        DSEC(broken, "train", with_ground_truth=False)


def test_real_dsec_calibration(shared_data):
    """The published DSEC rig: cam1-cam3 rectified at 480x640, baseline about 0.55 m, and the
    DSEC-style rectify_map route agrees with the direct forward map."""
    calib = shared_data / "calibration" / "dsec_cam_to_cam.yaml"
    import yaml

    data = yaml.safe_load(calib.read_text())
    rectify_map = _rectify_map(data, "3")
    assert rectify_map.shape == (480, 640, 2)
    geometry = intensity_event_geometry(calib, rectify_map)
    rect = geometry.rectification
    assert rect.size == (480, 640) and 0.54 < rect.baseline < 0.57
    assert 0.50 < geometry.baseline_12 < 0.52
    direct = event_forward_map(rect, "right")
    inside = np.all(np.abs(direct.xy) < 2000, axis=-1)
    assert np.abs(geometry.event_map.xy - direct.xy)[inside].max() < 0.05


def test_rectified_voxel_keeps_sub_pixel_positions(root):
    """The loader's voxel is the splat of the rectified events (no rounding to whole pixels);
    its ``right_events`` are the same events rounded."""
    from evstereo.events.io.dsec import DsecEventsFile
    from evstereo.rig.rectify import ForwardMap, rectify_events

    path, _ = root
    ds = DSEC(path, "train", num_bins=5, normalize_voxel=False)
    seq = ds.sequences[0]
    m = seq.right_map  # the written map is whole pixels: move it by a third of a pixel
    seq.right_map = ForwardMap(m.xy + np.float32(1 / 3), m.height, m.width)
    sample = ds[0]
    t1 = int(sample["t_us"])
    t0 = t1 - ds.window_us
    size = {"height": seq.right_map.raw_size[0], "width": seq.right_map.raw_size[1]}
    with DsecEventsFile(path / "zurich_city_00_a" / "events" / "right" / "events.h5", **size) as f:
        rectified = rectify_events(f.read(t0, t1), seq.right_map, subpixel=True)
    expected = rectified.to_voxel_grid(5, False, t0, t1, allow_empty=True)
    np.testing.assert_allclose(sample["right_voxel"].numpy(), expected, atol=1e-6)
    assert not np.allclose(rectified.x, np.rint(rectified.x))  # positions really are fractional
    np.testing.assert_array_equal(sample["right_events"].x, np.rint(rectified.x).astype(np.uint16))
