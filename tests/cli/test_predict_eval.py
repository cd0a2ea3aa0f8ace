"""`evstereo predict`: outputs (.npy, 16-bit .png, colour preview) and its errors."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.cli import main
from evstereo.cli import predict as _predict  # noqa: F401  (registers `predict`)
from evstereo.events import write
from evstereo.testing import random_events, tiny_stereo_run
from evstereo.viz import read_disparity_png, read_png, save_png

H, W = 24, 40


pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture
def inputs(tmp_path, rng):
    """A run folder of a tiny untrained voxel model, a left PNG and an events file."""
    run = tiny_stereo_run(tmp_path / "run")
    left = save_png(tmp_path / "left.png", rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    events = tmp_path / "events.npz"
    write(random_events(rng, 4000, H, W, span_us=60_000), events)
    return run, left, events


@pytest.mark.parametrize("suffix", [".npy", ".png"])
def test_predict_writes_disparity_and_preview(inputs, tmp_path, suffix):
    run, left, events = inputs
    out = tmp_path / f"disp{suffix}"
    argv = ["predict", "--left", str(left), "--events", str(events), "--model", str(run)]
    assert main([*argv, "--out", str(out), "--window-ms", "30"]) == 0
    disparity = np.load(out) if suffix == ".npy" else read_disparity_png(out)
    assert disparity.shape == (H, W) and disparity.dtype == np.float32
    finite = disparity[np.isfinite(disparity)]
    assert finite.size > 0 and finite.min() >= 0
    preview = read_png(tmp_path / "disp_color.png")
    assert preview.shape == (H, W, 3) and preview.dtype == np.uint8


def test_npy_and_png_agree(inputs, tmp_path):
    run, left, events = inputs
    base = ["predict", "--left", str(left), "--events", str(events), "--model", str(run)]
    assert main([*base, "--out", str(tmp_path / "a.npy")]) == 0
    assert main([*base, "--out", str(tmp_path / "a.png")]) == 0
    a, b = np.load(tmp_path / "a.npy"), read_disparity_png(tmp_path / "a.png")
    np.testing.assert_allclose(np.where(np.isfinite(b), b, 0), np.round(a * 256) / 256, atol=1e-6)


def test_size_mismatch_suggests_rectify(inputs, tmp_path, rng, capsys):
    run, left, _ = inputs
    other = tmp_path / "other.npz"
    write(random_events(rng, 500, H + 8, W, span_us=60_000), other)
    code = main(
        [
            "predict",
            "--left",
            str(left),
            "--events",
            str(other),
            "--model",
            str(run),
            "--out",
            str(tmp_path / "d.npy"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "evstereo rectify" in err and f"{H}x{W}" in err and f"{H + 8}x{W}" in err
    assert not (tmp_path / "d.npy").exists()


def test_missing_files_and_bad_outputs(inputs, tmp_path, capsys):
    run, left, events = inputs
    cases = [
        (["--left", str(tmp_path / "no.png"), "--events", str(events)], "no left image"),
        (["--left", str(left), "--events", str(tmp_path / "no.npz")], "no events file"),
    ]
    for args, message in cases:
        code = main(["predict", *args, "--model", str(run), "--out", str(tmp_path / "d.npy")])
        assert code == 2 and message in capsys.readouterr().err
    code = main(
        [
            "predict",
            "--left",
            str(left),
            "--events",
            str(events),
            "--model",
            str(run),
            "--out",
            str(tmp_path / "d.tif"),
        ]
    )
    assert code == 2 and ".npy or .png" in capsys.readouterr().err
    code = main(
        ["predict", "--left", str(left), "--events", str(events), "--model", "no-such-model",
         "--out", str(tmp_path / "d.npy")]
    )  # fmt: skip
    assert code == 2 and "no stereo model named 'no-such-model'" in capsys.readouterr().err


def test_an_intensity_model_takes_the_right_image(inputs, tmp_path, rng, capsys):
    """``--right IMAGE`` feeds an intensity-intensity net; an event net refuses it, and the
    right view must be given exactly once."""
    run, left, events = inputs
    gray_run = tiny_stereo_run(tmp_path / "gray", right_input="gray")
    right = save_png(tmp_path / "right.png", rng.integers(0, 256, (H, W), dtype=np.uint8))
    out = tmp_path / "d.npy"
    argv = ["predict", "--left", str(left), "--right", str(right), "--out", str(out)]
    assert main([*argv, "--model", str(gray_run)]) == 0
    disparity = np.load(out)
    assert disparity.shape == (H, W) and np.isfinite(disparity).all()
    capsys.readouterr()
    assert main([*argv, "--model", str(run)]) == 2
    assert "takes events" in capsys.readouterr().err
    both = [*argv, "--events", str(events), "--model", str(gray_run)]
    assert main(both) == 2
    assert "one of --events FILE and --right IMAGE" in capsys.readouterr().err
    small = save_png(tmp_path / "small.png", rng.integers(0, 256, (H, W - 4), dtype=np.uint8))
    code = main(
        [
            "predict",
            "--left",
            str(left),
            "--right",
            str(small),
            "--out",
            str(out),
            "--model",
            str(gray_run),
        ]
    )
    assert code == 2 and "rectify" in capsys.readouterr().err


def test_a_guided_model_predicts_through_the_cli(inputs, tmp_path, capsys):
    run, left, events = inputs
    out = tmp_path / "guided.npy"
    argv = ["predict", "--left", str(left), "--events", str(events), "--model", f"{run}+guided"]
    assert main([*argv, "--out", str(out), "--window-ms", "30"]) == 0
    said = capsys.readouterr().out
    assert "guided by sgbm-voxel matches (block " in said and "; strength 3, width 2)" in said
    guided = np.load(out)
    assert guided.shape == (H, W) and np.isfinite(guided).all() and guided.min() >= 0
    assert main(["info", "--model", f"{run}+guided"]) == 0
    assert "guided by sgbm-voxel" in capsys.readouterr().out
