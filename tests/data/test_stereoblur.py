"""Stereo Blur converter: EXR/PNG disparity, the synthetic sequence layout, SyntheticStereo, CLI."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.cli import main
from evstereo.data import SyntheticStereo
from evstereo.data.layouts import write_exr, write_stereoblur_sequence
from evstereo.data.stereoblur import convert_stereoblur, list_sequences, read_disparity
from evstereo.errors import FormatError
from evstereo.viz.images import write_disparity_png

openexr = pytest.importorskip("OpenEXR", reason="the OpenEXR package writes the test's .exr")


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    src = tmp_path_factory.mktemp("stereoblur")
    write_stereoblur_sequence(src, "HD720-a", frames=5, seed=1)
    write_stereoblur_sequence(src, "HD720-b", frames=5, seed=2, disparity_format="png", masks=False)
    dst = tmp_path_factory.mktemp("converted")
    index_path = convert_stereoblur(src, dst, fps=60, seed=3, max_motion_px=0.5)
    return src, dst, json.loads(index_path.read_text())


def test_layout_and_values(converted):
    src, dst, index = converted
    assert index["format"] == "evstereo-synthetic-stereo"
    assert [e["source"] for e in index["sequences"]] == ["HD720-a", "HD720-b"]
    with h5py.File(dst / "seq_00000.h5", "r") as f:
        assert f["left/sharp"].shape == (5, 32, 48, 3) and f["left/sharp"].dtype == np.uint8
        assert f["right/gray"].shape == (5, 32, 48)
        assert np.allclose(f["disparity/left"][()], 3.0) and np.allclose(
            f["disparity/right"][()], 3.0
        )
        assert f["frame_t_us"][()].tolist() == [0, 16667, 33333, 50000, 66667]
        assert f["mask/left"].shape == (5, 32, 48) and int(f["mask/left"][0].min()) == 255
        assert len(f["events/t"]) == index["sequences"][0]["events"] > 0
        assert np.isnan(f.attrs["focal_px"]) and f.attrs["family"] == "stereoblur"
        import cv2

        first = cv2.imread(str(src / "HD720-a" / "image_left" / "00000.png"))[..., ::-1]
        assert np.array_equal(f["left/sharp"][0], first)
    with h5py.File(dst / "seq_00001.h5", "r") as f:
        assert "mask" not in f and np.allclose(f["disparity/left"][()], 3.0)


def test_synthetic_stereo_reads_the_output(converted):
    _, dst, _ = converted
    ds = SyntheticStereo(dst, window_ms=30, num_bins=3)
    assert len(ds) == 2 * 3  # frames 0 and 1 (0, 16.7 ms) have no full 30 ms window
    sample = ds[3]
    assert sample["left"].shape == (3, 32, 48) and sample["right_voxel"].shape == (3, 32, 48)
    assert float(sample["disparity_left"].mean()) == pytest.approx(3.0)
    assert len(sample["right_events"]) > 0


def test_seed_gives_the_same_events(converted, tmp_path):
    src, dst, _ = converted
    convert_stereoblur(src, tmp_path, fps=60, seed=3, sequences=["HD720-a"])
    with h5py.File(dst / "seq_00000.h5", "r") as a, h5py.File(tmp_path / "seq_00000.h5", "r") as b:
        assert np.array_equal(a["events/t"][()], b["events/t"][()])
        assert np.array_equal(a["events/x"][()], b["events/x"][()])


@given(values=st.lists(st.floats(0.25, 200.0, width=32), min_size=6, max_size=6))
@settings(max_examples=20, deadline=None)
def test_read_disparity_round_trips(tmp_path_factory, values):
    folder = tmp_path_factory.mktemp("disp")
    d = np.array(values, np.float32).reshape(2, 3)
    d[0, 0] = np.nan
    write_exr(folder / "d.exr", d)
    assert np.array_equal(read_disparity(folder / "d.exr"), d, equal_nan=True)
    write_disparity_png(folder / "d.png", d)
    png = read_disparity(folder / "d.png")
    assert np.isnan(png[0, 0]) and np.allclose(png[1], d[1], atol=1 / 512)


def test_cli_and_errors(converted, tmp_path):
    src, _, _ = converted
    code = main(
        ["convert-stereoblur", str(src), "--out", str(tmp_path / "o"), "--fps", "60",
         "--sequence", "HD720-b", "--max-motion-px", "0"]
    )  # fmt: skip
    assert (
        code == 0 and len(json.loads((tmp_path / "o" / "index.json").read_text())["sequences"]) == 1
    )
    assert main(["convert-stereoblur", str(tmp_path / "none"), "--out", str(tmp_path / "x")]) == 2
    with pytest.raises(FormatError, match="not in"):
        convert_stereoblur(src, tmp_path / "y", sequences=["missing"])
    (tmp_path / "empty" / "seq" / "image_right").mkdir(parents=True)
    with pytest.raises(FormatError, match="no image_left/"):
        convert_stereoblur(tmp_path / "empty", tmp_path / "z")
    assert list_sequences(src) == ["HD720-a", "HD720-b"]
