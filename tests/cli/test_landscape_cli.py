"""`evstereo landscape`: the files it writes, the reference it takes, its errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evstereo.cli import main
from evstereo.events import write
from evstereo.testing import random_events, tiny_stereo_run
from evstereo.viz import read_png, save_png

H, W = 24, 40
FAST = ["--max-shift-px", "2", "--step-px", "0.5", "--max-shift-y-px", "1"]

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture
def recording(tmp_path, rng):
    """A left PNG, a right events file and a constant ground-truth disparity."""
    left = save_png(tmp_path / "left.png", rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    events = tmp_path / "events.npz"
    write(random_events(rng, 4000, H, W, span_us=60_000), events)
    gt = tmp_path / "gt.npy"
    np.save(gt, np.full((H, W), 3.0, np.float32))
    return left, events, gt


def test_writes_json_curves_and_heat_maps(recording, tmp_path):
    left, events, gt = recording
    out = tmp_path / "out"
    argv = ["landscape", "--left", str(left), "--events", str(events), "--disparity", str(gt)]
    argv += ["--out", str(out), "--inputs", "voxel,count", "--losses", "l1,ssim_grad", *FAST]
    assert main(argv) == 0
    record = json.loads((out / "landscape.json").read_text())
    assert record["reference"]["kind"] == "ground truth"
    assert record["reference"]["left_right_check"] is False
    assert record["grid"]["x_px"] == [-2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0]
    assert record["grid"]["y_px"] == [-1.0, 0.0, 1.0]
    assert set(record["inputs"]) == {"voxel", "count"}
    l1 = record["inputs"]["voxel"]["losses"]["l1"]
    assert len(l1["curve"]) == 9 and np.shape(l1["heat"]) == (3, 5)
    assert -2.0 <= l1["argmin_x_px"] <= 2.0 and l1["pixels"] > 0
    assert "paper_claim" not in record["inputs"]["voxel"]  # two of the four losses only
    for name in ("curves.png", "heatmaps.png"):
        image = read_png(out / name)
        assert image.ndim == 3 and image.shape[2] == 3 and image.shape[0] > 100


def test_model_reference_and_its_own_input(recording, tmp_path):
    left, events, _ = recording
    run = tiny_stereo_run(tmp_path / "run")
    out = tmp_path / "out"
    argv = ["landscape", "--left", str(left), "--events", str(events), "--model", str(run)]
    argv += ["--out", str(out), "--inputs", "count", "--losses", "l1,l1_grad,ssim,ssim_grad"]
    assert main([*argv, *FAST, "--window-ms", "30"]) == 0
    record = json.loads((out / "landscape.json").read_text())
    assert record["reference"]["kind"] == "model"
    assert record["reference"]["window_ms"] == 30.0
    assert list(record["inputs"]) == ["model (voxel)", "count"]
    assert record["inputs"]["count"]["paper_claim"] in ("agrees", "partly", "disagrees")


def test_needs_a_reference(recording, tmp_path, capsys):
    left, events, _ = recording
    argv = ["landscape", "--left", str(left), "--events", str(events), "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--disparity" in err and "--model" in err


def test_bad_input_and_bad_shape_exit_2(recording, tmp_path, capsys):
    left, events, gt = recording
    base = ["landscape", "--left", str(left), "--events", str(events), "--disparity", str(gt)]
    base += ["--out", str(tmp_path / "out"), *FAST]
    assert main([*base, "--inputs", "sgbm"]) == 2
    assert "unknown right inputs ['sgbm']" in capsys.readouterr().err
    np.save(gt, np.zeros((H, W + 1), np.float32))
    assert main([*base, "--inputs", "count"]) == 2
    assert "the disparity is (24, 41) but the image is (24, 40)" in capsys.readouterr().err
    assert not (tmp_path / "out" / "landscape.json").exists()
