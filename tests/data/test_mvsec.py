"""MVSEC loader: the published layout, disparity from depth, DDES splits, rectification, errors."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.data import collate
from evstereo.data.layouts import write_mvsec_rectify_maps, write_mvsec_sequence
from evstereo.data.mvsec import FX_B, MVSEC, depth_to_disparity, mvsec_split
from evstereo.errors import ConfigError, FormatError


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    out = tmp_path_factory.mktemp("mvsec")
    scene = write_mvsec_sequence(out, "indoor_flying1", depth_frames=4, seed=2)
    return out, scene


def test_samples_keys_shapes_and_values(root):
    path, scene = root
    ds = MVSEC(path, ["indoor_flying1"])
    assert len(ds) == 4  # the first depth time is 100 ms in: every 50 ms window fits
    sample = ds[2]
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
    assert sample["left"].shape == (3, 260, 346) and sample["right_voxel"].shape == (5, 260, 346)
    assert sample["t_us"] == int(scene.depth_t_us[2]) and sample["frame_index"] == 2
    nearest = int(np.argmin(np.abs(scene.image_t_us - sample["t_us"])))
    with h5py.File(scene.data, "r") as f:
        image = f["davis/left/image_raw"][nearest] / 255.0
        rows = f["davis/right/events"][()]
    assert np.allclose(sample["left"][1].numpy(), image, atol=1e-6)
    t = np.rint(rows[:, 2] * 1e6).astype(np.int64)
    inside = (t >= sample["t_us"] - 50_000) & (t < sample["t_us"])
    assert len(sample["right_events"]) == int(inside.sum()) > 0
    assert np.array_equal(sample["right_events"].x, rows[inside, 0].astype(np.uint16))
    d = sample["disparity_left"][0].numpy()
    expected = depth_to_disparity(scene.depth_m[2], FX_B["indoor_flying"])
    assert np.array_equal(d, expected, equal_nan=True)
    assert np.isnan(d[:10]).all() and np.nanmax(d) <= 37.0
    assert np.isnan(d[20, 0]) and np.isfinite(d[20, -1])  # 0.4 m -> 49.9 px: masked
    assert "disparity_right" not in sample and "right_gray" not in sample
    assert collate([ds[0], ds[1]])["right_voxel"].shape == (2, 5, 260, 346)


def test_without_ground_truth_and_frame_selection(root):
    path, _ = root
    ds = MVSEC(path, {"indoor_flying1": [1, 3, 99]}, with_ground_truth=False, num_bins=3)
    assert [ds[i]["frame_index"] for i in range(len(ds))] == [1, 3]
    assert "disparity_left" not in ds[0] and ds[0]["right_voxel"].shape == (3, 260, 346)


@given(depth=st.floats(0.05, 100.0), fx_b=st.sampled_from(sorted(FX_B.values())))
@settings(max_examples=30, deadline=None)
def test_depth_to_disparity_property(depth, fx_b):
    d = depth_to_disparity(np.array([[depth, np.nan, -1.0, 0.0]]), fx_b)
    assert np.isnan(d[0, 1:]).all()
    if fx_b / depth <= 37.0:
        assert d[0, 0] == pytest.approx(fx_b / depth, rel=1e-6)
    else:
        assert np.isnan(d[0, 0])


def test_ddes_splits():
    assert mvsec_split(1, "train") == {"indoor_flying2": None, "indoor_flying3": None}
    assert mvsec_split(1, "test") == {"indoor_flying1": range(140, 1201)}
    assert mvsec_split(3, "train") == {"indoor_flying1": None, "indoor_flying2": None}
    test3 = mvsec_split(3, "test")["indoor_flying3"]
    assert (test3.start, test3.stop - 1) == (73, 1615)
    assert mvsec_split(2, "test")["indoor_flying2"] == range(120, 1421)
    with pytest.raises(ConfigError, match="split must be one of"):
        mvsec_split(4, "test")
    with pytest.raises(ConfigError, match="part must be"):
        mvsec_split(1, "val")


def test_split_selects_the_test_frames(root):
    path, _ = root
    ds = MVSEC(path, "test", split=1)  # frames 140-1200 of a 4-frame file: none
    assert len(ds) == 0


def test_rectification_maps_move_events_and_image(root, tmp_path):
    path, _ = root
    maps = write_mvsec_rectify_maps(tmp_path / "calib", shift_px=(2.0, 0.0))
    plain = MVSEC(path, ["indoor_flying1"])[1]
    moved = MVSEC(path, ["indoor_flying1"], rectify_maps=maps)[1]
    ev0, ev1 = plain["right_events"], moved["right_events"]
    kept = ev0.x < 344
    assert np.array_equal(ev1.x, ev0.x[kept] + 2) and np.array_equal(ev1.t, ev0.t[kept])
    assert torch.allclose(moved["left"][0, :, 2:], plain["left"][0, :, :-2], atol=1e-5)
    assert float(moved["left"][0, :, 0].abs().max()) == 0.0


def test_errors(root, tmp_path):
    path, _ = root
    with pytest.raises(FormatError, match="indoor_flying2_data.hdf5"):
        MVSEC(path, ["indoor_flying2"])
    with pytest.raises(ConfigError, match="needs split"):
        MVSEC(path, "test")
    with pytest.raises(ConfigError, match="rectified left view"):
        MVSEC(path, ["indoor_flying1"], camera_pair=("right", "left"))
    with pytest.raises(ConfigError, match="unknown MVSEC scene"):
        MVSEC(path, ["outdoor_evening1"])
    only_data = tmp_path / "only"
    write_mvsec_sequence(only_data, "outdoor_day1", depth_frames=2)
    (only_data / "outdoor_day1_gt.hdf5").unlink()
    with pytest.raises(FormatError, match="outdoor_day1_gt.hdf5"):
        MVSEC(only_data, ["outdoor_day1"])
    ds = MVSEC(only_data, ["outdoor_day1"], with_ground_truth=False)
    assert len(ds) > 0 and ds[0]["left"].shape == (3, 260, 346)  # image times as samples
    with pytest.raises(FormatError, match="rectification map"):
        MVSEC(path, ["indoor_flying1"], rectify_maps=tmp_path / "nothing")
