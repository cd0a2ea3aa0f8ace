"""The demo end to end on a tiny untrained model (the shipped default is checked by hand)."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.cli import main
from evstereo.demo import run_demo, synthetic_inputs, user_inputs
from evstereo.stereo import Modality
from evstereo.train.export import WEIGHTS_NAME, save_stereo_weights
from evstereo.viz import save_png
from tests.test_pipeline import tiny_net


@pytest.fixture(scope="module")
def inputs():
    return synthetic_inputs(seed=3)


@pytest.fixture
def model_dir(tmp_path):
    data = {"right_input": "voxel", "num_bins": 5, "window_ms": 50}
    card = {"command": "pytest", "data": data, "seed": 0, "metrics": {}}
    save_stereo_weights(tiny_net(Modality("voxel", 5)), tmp_path / WEIGHTS_NAME, card)
    return tmp_path


pytestmark = pytest.mark.usefixtures("one_thread")


def test_synthetic_inputs_cover_the_exposure(inputs):
    start, end = inputs.exposure_us
    assert inputs.events.t[0] <= start and inputs.events.t[-1] >= end
    assert inputs.left.shape == (128, 160, 3) and inputs.events.sensor_size == (128, 160)
    assert np.nanmax(inputs.disparity_left) > 5


def test_demo_writes_the_report_with_every_panel(inputs, model_dir, tmp_path):
    out = tmp_path / "demo"
    result = run_demo(out, inputs=inputs, model=str(model_dir))
    html = result.report_path.read_text()
    for name in ("left", "events", "reconstruction", "disparity", "disparity_gt",
                 "events_before", "events_after", "blurred", "deblurred", "deblurred_true", "sharp"):  # fmt: skip
        assert (out / f"{name}.png").is_file()
        assert f'src="{name}.png"' in html
    steps = [row["step"] for row in result.metrics]
    assert steps == [
        "disparity (left view)", "blurred input", "EDI, unaligned events",
        "EDI, events moved by the predicted D^r", "EDI, aligned events",
        "EDI, events aligned by the true disparity",
    ]  # fmt: skip
    assert 0 <= result.metrics[0]["EPE px"] < 64
    assert all(10 < row["PSNR dB"] < 60 for row in result.metrics[1:])
    # the event camera is monochrome: the luminance PSNR is reported beside the RGB one
    assert all(10 < row["PSNR Y dB"] < 60 for row in result.metrics[1:])
    psnr = {row["step"]: row["PSNR dB"] for row in result.metrics[1:]}
    # the blur-heavy default scene: true alignment sharpens it (a tiny untrained model may not)
    assert psnr["EDI, events aligned by the true disparity"] > psnr["blurred input"] + 1.0
    assert "PSNR" in html and "dB" in html
    d = np.load(out / "disparity_left.npy")
    assert d.shape == (128, 160) and np.all(d >= 0)


def test_demo_on_a_user_pair_has_no_ground_truth_panels(inputs, model_dir, tmp_path, capsys):
    from evstereo.events import write

    save_png(tmp_path / "left.png", inputs.left)
    write(inputs.events, tmp_path / "events.h5")
    pair = user_inputs(tmp_path / "left.png", tmp_path / "events.h5", t_us=inputs.t_us)
    assert pair.disparity_left is None and pair.left.shape == (128, 160, 3)
    out = tmp_path / "mine"
    code = main(["demo", "--left", str(tmp_path / "left.png"), "--events",
                 str(tmp_path / "events.h5"), "--t-us", str(inputs.t_us),
                 "--model", str(model_dir), "--out", str(out)])  # fmt: skip
    assert code == 0
    assert (out / "report.html").is_file() and not (out / "disparity_gt.png").exists()
    assert "report:" in capsys.readouterr().out


def test_demo_needs_both_files(tmp_path, capsys):
    assert main(["demo", "--left", str(tmp_path / "x.png"), "--out", str(tmp_path)]) == 2
    assert "both --left and --events" in capsys.readouterr().err
