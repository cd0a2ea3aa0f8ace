"""Tests of frame reading, optical-flow upsampling and the simulate-video command."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from evstereo.cli import main
from evstereo.errors import ConfigError, FormatError
from evstereo.sim import EventSimulator
from evstereo.sim.video import (
    events_from_video,
    interpolate_pair,
    read_frames,
    to_linear_luminance,
    upsample_frames,
)

H, W = 40, 48


def _pattern(shift_px: float) -> np.ndarray:
    """A smooth texture translated right by ``shift_px``, (H, W) float32 in [0.1, 0.9]."""
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    x = xx - shift_px
    value = 0.5 + 0.2 * np.sin(x * 0.35) * np.cos(yy * 0.3) + 0.2 * np.sin(x * 0.13 + yy * 0.21)
    return value.astype(np.float32)


def _write_folder(folder: Path, n: int, speed_px: float, stamps: str | None) -> None:
    folder.mkdir()
    for i in range(n):
        gray = np.round(np.power(_pattern(i * speed_px), 1 / 2.4) * 255).astype(np.uint8)
        cv2.imwrite(str(folder / f"frame_{i:04d}.png"), gray)
    if stamps is not None:
        (folder / "timestamps.txt").write_text(stamps)


def test_linear_luminance_undoes_srgb():
    gray = np.array([[0, 128, 255]], dtype=np.uint8)
    lin = to_linear_luminance(gray)
    np.testing.assert_allclose(lin, [[0.0, 0.2158605, 1.0]], atol=1e-5)
    bgr = np.zeros((1, 1, 3), dtype=np.uint8)
    bgr[..., 1] = 255  # pure green
    assert to_linear_luminance(bgr)[0, 0] == pytest.approx(0.7152, abs=1e-4)
    assert to_linear_luminance(np.full((2, 2), 65535, np.uint16)).max() == pytest.approx(1.0)


def test_read_folder_with_timestamps_in_seconds_and_us(tmp_path):
    _write_folder(tmp_path / "s", 3, 1.0, "0.0\n0.01\n0.025\n")
    frames, times = read_frames(tmp_path / "s")
    assert frames.shape == (3, H, W) and frames.dtype == np.float32
    assert times.tolist() == [0, 10_000, 25_000]
    _write_folder(tmp_path / "us", 3, 1.0, "# DSEC style\n100\n200\n\n300\n")
    assert read_frames(tmp_path / "us")[1].tolist() == [100, 200, 300]
    _write_folder(tmp_path / "fps", 3, 1.0, None)
    assert read_frames(tmp_path / "fps", fps=50)[1].tolist() == [0, 20_000, 40_000]
    with pytest.raises(ConfigError, match="--fps"):
        read_frames(tmp_path / "fps")
    (tmp_path / "us" / "timestamps.txt").write_text("1\n2\n")
    with pytest.raises(FormatError, match="2 times but the folder has 3 images"):
        read_frames(tmp_path / "us")
    with pytest.raises(FormatError, match="neither"):
        read_frames(tmp_path / "missing")


def test_read_video_file(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (W, H))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for i in range(4):
        gray = np.round(_pattern(i) * 255).astype(np.uint8)
        writer.write(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))
    writer.release()
    frames, times = read_frames(path)
    assert frames.shape == (4, H, W)
    assert times.tolist() == [0, 40_000, 80_000, 120_000]


@pytest.mark.parametrize("speed", [0.4, 1.5, 3.0])
def test_inserted_frames_grow_with_speed(speed):
    inserted = interpolate_pair(_pattern(0), _pattern(speed), 0, 10_000, max_motion_px=0.5)
    expected = int(np.ceil(speed / 0.5)) - 1
    assert abs(len(inserted) - expected) <= 1
    assert [t for _, t in inserted] == sorted({t for _, t in inserted})
    assert all(0 < t < 10_000 for _, t in inserted)


def test_interpolated_frame_is_close_to_the_true_one():
    a, b, truth = _pattern(0), _pattern(3.0), _pattern(1.5)
    inserted = interpolate_pair(a, b, 0, 1000, max_motion_px=2.0)
    assert len(inserted) == 1
    mid, t = inserted[0]
    assert t == 500
    inner = (slice(6, -6), slice(6, -6))  # away from the borders flow cannot see
    error = np.abs(mid - truth)[inner].mean()
    blend = np.abs(0.5 * (a + b) - truth)[inner].mean()
    assert error < 0.01 and error < 0.25 * blend


def test_upsample_frames_keeps_the_inputs():
    frames = np.stack([_pattern(0), _pattern(2.0), _pattern(2.2)])
    times = np.array([0, 1000, 2000])
    up, up_times = upsample_frames(frames, times, max_motion_px=0.5)
    assert len(up) > 3 and np.all(np.diff(up_times) > 0)
    for frame, t in zip(frames, times, strict=True):
        np.testing.assert_array_equal(up[list(up_times).index(t)], frame)


def test_events_from_video_streams_like_batch(tmp_path):
    _write_folder(tmp_path / "f", 5, 1.0, None)
    streamed = events_from_video(tmp_path / "f", "clean", 0.5, fps=100, seed=3)
    frames, times = upsample_frames(*read_frames(tmp_path / "f", fps=100), max_motion_px=0.5)
    batch = EventSimulator.from_preset("clean", H, W, seed=3).simulate(frames, times)
    assert len(streamed) > 100
    assert streamed.equals(batch)


def test_cli_simulate_video_writes_events(tmp_path, capsys):
    io = pytest.importorskip("evstereo.events.io", reason="events writer not available")
    _write_folder(tmp_path / "f", 4, 1.0, "0\n5000\n10000\n15000\n")
    out = tmp_path / "out" / "events.h5"
    code = main(["simulate-video", str(tmp_path / "f"), "--out", str(out), "--seed", "1"])
    assert code == 0, capsys.readouterr().err
    assert "events" in capsys.readouterr().out
    events = io.read(out)
    one = tmp_path / "one.h5"
    argv = ["simulate-video", str(tmp_path / "f"), "--out", str(one), "--seed", "1"]
    assert main([*argv, "--threads", "1"]) == 0
    assert io.read(one).equals(events)  # the same bytes on one thread
    assert main([*argv, "--threads", "0"]) == 2  # refused by the option's bounds
    assert (events.height, events.width) == (H, W)
    assert len(events) > 50 and np.all(np.diff(events.t) >= 0)
    assert events.t.min() >= 0 and events.t.max() <= 15_000


def test_cli_reports_missing_fps(tmp_path, capsys):
    _write_folder(tmp_path / "f", 2, 1.0, None)
    code = main(["simulate-video", str(tmp_path / "f"), "--out", str(tmp_path / "e.h5")])
    assert code == 2
    assert "--fps" in capsys.readouterr().err
    assert not (tmp_path / "e.h5").exists()
