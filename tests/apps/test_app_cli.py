"""The align, deblur and interpolate commands: files written, exit codes, error messages."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evstereo.apps import edi
from evstereo.cli import main
from evstereo.events import read, write
from evstereo.viz import save_png


@pytest.fixture
def files(tmp_path, ideal_case):
    case = ideal_case
    write(case.events, tmp_path / "events.h5", format="dsec")
    save_png(tmp_path / "blurred.png", edi.encode(case.blurred * 4, 2.2))
    save_png(tmp_path / "f0.png", edi.encode(case.at(20_000) * 4, 2.2))
    save_png(tmp_path / "f1.png", edi.encode(case.at(100_000) * 4, 2.2))
    np.save(tmp_path / "d.npy", np.full((16, 64), 2.0, np.float32))
    save_png(tmp_path / "small.png", np.zeros((8, 8), np.float32))
    return tmp_path


def test_align_writes_events_and_overlays(files):
    out = files / "out" / "aligned.h5"
    code = main(["align", "--left", str(files / "blurred.png"), "--events",
                 str(files / "events.h5"), "--disparity", str(files / "d.npy"), "--out", str(out)])  # fmt: skip
    assert code == 0
    aligned = read(out)
    original = read(files / "events.h5")
    keep = original.x < 62
    np.testing.assert_array_equal(aligned.x, original.x[keep] + 2)
    for name in ("aligned_before.png", "aligned_after.png"):
        assert (out.parent / name).stat().st_size > 0
    code = main(["align", "--left", str(files / "blurred.png"), "--events",
                 str(files / "events.h5"), "--disparity", str(files / "d.npy"),
                 "--disparity-view", "left", "--t-end-us", "60000", "--window-ms", "20",
                 "--out", str(files / "w" / "a.h5")])  # fmt: skip
    assert code == 0
    windowed = read(files / "w" / "a.h5")
    assert len(windowed) and windowed.t.min() >= 40_000 and windowed.t.max() < 60_000


def test_align_errors(files, capsys):
    base = ["align", "--events", str(files / "events.h5"), "--out", str(files / "x.h5")]
    assert main([*base, "--left", str(files / "small.png"), "--disparity",
                 str(files / "d.npy")]) == 2  # fmt: skip
    assert "8x8 but the events are on a 16x64 sensor" in capsys.readouterr().err
    assert main([*base, "--left", str(files / "blurred.png")]) == 2
    assert "exactly one of --disparity" in capsys.readouterr().err
    assert main([*base, "--left", str(files / "blurred.png"), "--model", "nonexistent"]) == 2
    assert "no stereo model" in capsys.readouterr().err
    assert main([*base, "--left", str(files / "blurred.png"), "--disparity",
                 str(files / "d.npy"), "--lr-check", "1"]) == 2  # fmt: skip
    assert "--lr-check needs --model" in capsys.readouterr().err


def test_deblur_writes_frames(files):
    out = files / "db"
    code = main(["deblur", "--image", str(files / "blurred.png"), "--events",
                 str(files / "events.h5"), "--t-start-us", "20000", "--t-end-us", "80000",
                 "--frames", "2", "--c", "0.2", "--out", str(out)])  # fmt: skip
    assert code == 0
    summary = json.loads((out / "deblur.json").read_text())
    assert summary["c"] == 0.2 and summary["times_us"] == [35_000, 65_000]
    assert (out / "frame_000.png").is_file() and (out / "frame_001.png").is_file()


def test_deblur_errors(files, capsys):
    base = ["deblur", "--events", str(files / "events.h5"), "--out", str(files / "e")]
    code = main([*base, "--image", str(files / "blurred.png"), "--t-start-us", "50000",
                 "--t-end-us", "400000"])  # fmt: skip
    assert code == 2
    assert "must cover the exposure" in capsys.readouterr().err
    code = main([*base, "--image", str(files / "small.png"), "--t-start-us", "1000",
                 "--t-end-us", "9000"])  # fmt: skip
    assert code == 2
    assert "16x64 sensor" in capsys.readouterr().err


def test_interpolate_writes_frames(files):
    out = files / "ip"
    code = main(["interpolate", "--frame0", str(files / "f0.png"), "--frame1",
                 str(files / "f1.png"), "--t0-us", "20000", "--t1-us", "100000", "--events",
                 str(files / "events.h5"), "--num", "3", "--out", str(out)])  # fmt: skip
    assert code == 0
    summary = json.loads((out / "interpolate.json").read_text())
    assert summary["times_us"] == [40_000, 60_000, 80_000]
    assert summary["c"] == pytest.approx(0.2, rel=0.1)
    assert sorted(p.name for p in out.glob("*.png")) == [f"frame_00{k}.png" for k in range(3)]


def test_align_refine_is_the_library_refinement(files, capsys):
    from evstereo.apps import align_events, refine_right_disparity
    from evstereo.cli.align import load_frame

    out = files / "r" / "aligned.h5"
    base = ["align", "--left", str(files / "blurred.png"), "--events", str(files / "events.h5"),
            "--disparity", str(files / "d.npy"), "--out", str(out)]  # fmt: skip
    assert main([*base, "--refine"]) == 0
    assert json.loads(out.with_suffix(".json").read_text())["refined"] is True
    raw = read(files / "events.h5")
    d = refine_right_disparity(np.load(files / "d.npy"), raw, load_frame(files / "blurred.png"))
    assert not np.all(d == 2.0)  # the refinement moved some pixels
    expected = align_events(raw, d)
    aligned = read(out)
    for field in "xytp":
        np.testing.assert_array_equal(getattr(aligned, field), getattr(expected, field))
    assert main([*base, "--refine", "--disparity-view", "left"]) == 2
    assert "--refine needs a right-view disparity" in capsys.readouterr().err


def test_align_with_model_and_lr_check(files):
    out = files / "m" / "aligned.h5"
    base = ["align", "--left", str(files / "blurred.png"), "--events", str(files / "events.h5"),
            "--model", "default"]  # fmt: skip
    assert main([*base, "--out", str(out)]) == 0
    all_events = json.loads(out.with_suffix(".json").read_text())
    assert main([*base, "--lr-check", "1", "--out", str(out)]) == 0
    checked = json.loads(out.with_suffix(".json").read_text())
    assert checked["lr_check_px"] == 1.0 and all_events["lr_check_px"] is None
    assert checked["events_in"] == all_events["events_in"]
    assert checked["events_aligned"] <= all_events["events_aligned"]
    assert len(read(out)) == checked["events_aligned"]


@pytest.mark.parametrize("extra", [[], ["--lr-check", "1"], ["--method", "pull"]])
def test_align_then_deblur_and_interpolate_on_the_same_window(files, extra, capsys):
    """The chain of the docs: align the window [T - W, T), then deblur its exposure and
    interpolate inside it (half open everywhere; the window's last event is before T)."""
    out = files / "chain" / "aligned.h5"
    assert main(["align", "--left", str(files / "blurred.png"), "--events",
                 str(files / "events.h5"), "--model", "default", "--t-end-us", "80000",
                 "--window-ms", "60", *extra, "--out", str(out)]) == 0  # fmt: skip
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["window_us"] == [20_000, 80_000]
    aligned = read(out)
    assert len(aligned) and aligned.t.min() >= 20_000 and aligned.t.max() < 80_000
    db = files / "chain" / "db"
    code = main(["deblur", "--image", str(files / "blurred.png"), "--events", str(out),
                 "--t-start-us", "20000", "--t-end-us", "80000", "--c", "0.2",
                 "--max-log-correction", "0.6", "--out", str(db)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    summary = json.loads((db / "deblur.json").read_text())
    assert summary["times_us"] == [50_000] and summary["max_log_correction"] == 0.6
    ip = files / "chain" / "ip"
    code = main(["interpolate", "--frame0", str(files / "f0.png"), "--frame1",
                 str(files / "blurred.png"), "--t0-us", "20000", "--t1-us", "80000", "--events",
                 str(out), "--num", "1", "--c", "0.2", "--out", str(ip)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    # one microsecond past the aligned window is not covered
    code = main(["deblur", "--image", str(files / "blurred.png"), "--events", str(out),
                 "--t-start-us", "20000", "--t-end-us", "80001", "--out", str(db)])  # fmt: skip
    assert code == 2
    assert "span only [20000, 80000) us" in capsys.readouterr().err


def test_align_pull_needs_a_left_disparity(files, capsys):
    base = ["align", "--left", str(files / "blurred.png"), "--events", str(files / "events.h5"),
            "--disparity", str(files / "d.npy"), "--method", "pull", "--out",
            str(files / "p" / "a.h5")]  # fmt: skip
    assert main(base) == 2
    assert "--method pull needs a left-view disparity" in capsys.readouterr().err
    assert main([*base, "--disparity-view", "left"]) == 0
    aligned, raw = read(files / "p" / "a.h5"), read(files / "events.h5")
    # D^l = 2 everywhere: left column x takes right column x - 2, columns 0 and 1 get nothing
    keep = raw.x < 62
    np.testing.assert_array_equal(aligned.x, raw.x[keep] + 2)
    np.testing.assert_array_equal(aligned.t, raw.t[keep])


def test_deblur_with_the_lin_log_response(files, capsys):
    """``--response lin-log`` solves EDI under the sensor's curve: the log model's frame where
    the scene is above the knee (all of this one at the default knee), another below it; it is
    recorded in deblur.json; a bad knee or response is one line, exit 2."""
    base = ["deblur", "--image", str(files / "blurred.png"), "--events",
            str(files / "events.h5"), "--t-start-us", "20000", "--t-end-us", "80000",
            "--c", "0.2"]  # fmt: skip
    assert main([*base, "--out", str(files / "log")]) == 0
    assert main([*base, "--response", "lin-log", "--out", str(files / "ll")]) == 0
    summary = json.loads((files / "ll" / "deblur.json").read_text())
    assert summary["response"] == "lin-log" and summary["knee"] == pytest.approx(20 / 255)
    assert main([*base, "--response", "lin-log", "--knee", "0.95", "--out", str(files / "hi")]) == 0
    from evstereo.viz import read_png

    log_frame, default_knee, high_knee = (
        read_png(files / name / "frame_000.png").astype(float) for name in ("log", "ll", "hi")
    )
    assert np.array_equal(log_frame, default_knee)
    assert np.abs(log_frame - high_knee).max() > 2
    capsys.readouterr()
    assert main([*base, "--response", "lin-log", "--knee", "2", "--out", str(files / "k")]) == 2
    assert "--knee / --sensor-gain" in capsys.readouterr().err
    assert main([*base, "--response", "exp", "--out", str(files / "r")]) == 2
    assert "--response must be log or lin-log" in capsys.readouterr().err


def test_align_pull_fattens_the_foreground_first(files, capsys):
    from evstereo.apps import fatten_foreground, gather_events_to_left, visible_in_right
    from evstereo.apps.align import DEFAULT_FATTEN_PX

    raw = read(files / "events.h5")
    d = np.full(raw.sensor_size, 2.0, np.float32)
    d[:, 20:30] = 6.0  # a near stripe
    np.save(files / "step.npy", d)
    base = ["align", "--left", str(files / "blurred.png"), "--events", str(files / "events.h5"),
            "--disparity", str(files / "step.npy"), "--disparity-view", "left",
            "--method", "pull"]  # fmt: skip
    for fatten, extra in (
        (DEFAULT_FATTEN_PX, []),
        (0, ["--fatten-px", "0"]),
        (5, ["--fatten-px", "5"]),
    ):
        out = files / f"fat{fatten}" / "a.h5"
        assert main([*base, *extra, "--out", str(out)]) == 0
        assert json.loads(out.with_suffix(".json").read_text())["fatten_px"] == fatten
        fat = fatten_foreground(d, fatten)
        expected = gather_events_to_left(raw, fat, visible=visible_in_right(fat))
        aligned = read(out)
        np.testing.assert_array_equal(aligned.x, expected.x)
        np.testing.assert_array_equal(aligned.t, expected.t)
    assert not np.array_equal(read(files / "fat0" / "a.h5").x, read(files / "fat5" / "a.h5").x)
    push = ["align", "--left", str(files / "blurred.png"), "--events", str(files / "events.h5"),
            "--disparity", str(files / "d.npy"), "--fatten-px", "2", "--out",
            str(files / "fp" / "a.h5")]  # fmt: skip
    assert main(push) == 2
    assert "--fatten-px applies to --method pull" in capsys.readouterr().err
    assert main([*base, "--fatten-px", "-1", "--out", str(files / "fn" / "a.h5")]) == 2
    assert "must be >= 0, got -1" in capsys.readouterr().err


def test_align_help_names_the_default_fattening(capsys):
    from evstereo.apps.align import DEFAULT_FATTEN_PX

    assert main(["align", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.replace("│", " ").split())
    assert f"(default: {DEFAULT_FATTEN_PX}, chosen on" in text


def test_align_with_a_guided_model(files):
    out = files / "g" / "aligned.h5"
    base = ["align", "--left", str(files / "blurred.png"), "--events", str(files / "events.h5")]
    assert main([*base, "--model", "default+guided", "--out", str(out)]) == 0
    guided = json.loads(out.with_suffix(".json").read_text())
    assert guided["events_aligned"] == len(read(out)) > 0
    assert guided["model"] == "default+guided"
