"""``evstereo rectify`` and ``evstereo sync`` end to end on tiny files."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from evstereo.cli import main
from evstereo.events import Events
from evstereo.rig.toy import ToyScene, simulate_events

io = pytest.importorskip(
    "evstereo.events.io", reason="evstereo.events.io (read/write) is not there yet"
)


def test_rectify_writes_image_events_check_and_json(tmp_path, rng):
    K1 = np.array([[150.0, 0, 80], [0, 150.0, 60], [0, 0, 1]])
    K2 = np.array([[60.0, 0, 40], [0, 60.0, 30], [0, 0, 1]])
    calib = tmp_path / "stereo.npz"
    np.savez(
        calib,
        K1=K1,
        D1=np.array([-0.1, 0.01, 0, 0]),
        K2=K2,
        D2=np.zeros(4),
        R=cv2.Rodrigues(np.array([0.0, 0.02, 0.0]))[0],
        T=np.array([-0.1, 0, 0]),
        image_size1=[160, 120],
        image_size2=[80, 60],
    )
    image = (rng.uniform(0, 255, (120, 160, 3))).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "left.png"), image)
    n = 500
    ev = Events(
        x=rng.integers(0, 80, n),
        y=rng.integers(0, 60, n),
        t=np.arange(n) * 100,
        p=rng.choice([-1, 1], n),
        height=60,
        width=80,
    )
    io.write(ev, tmp_path / "events.h5")
    out = tmp_path / "out"
    code = main(
        [
            "rectify",
            "--calib",
            str(calib),
            "--left",
            str(tmp_path / "left.png"),
            "--events",
            str(tmp_path / "events.h5"),
            "--out",
            str(out),
            "--size",
            "48x64",
        ]
    )
    assert code == 0
    rect = cv2.imread(str(out / "left_rectified.png"))
    assert rect.shape == (48, 64, 3)
    check = cv2.imread(str(out / "epipolar_check.png"))
    assert check.shape == (48, 128, 3)
    moved = io.read(out / "events_rectified.h5")
    assert (moved.height, moved.width) == (48, 64) and 0 < len(moved) <= n
    summary = json.loads((out / "rectification.json").read_text())
    assert summary["events_kept"] == len(moved) and summary["baseline"] == pytest.approx(0.1)
    assert (
        main(
            [
                "rectify",
                "--calib",
                str(calib),
                "--left",
                str(tmp_path / "left.png"),
                "--events",
                str(tmp_path / "events.h5"),
                "--out",
                str(out),
                "--size",
                "big",
            ]
        )
        == 2
    )


def test_sync_from_triggers_and_activity(tmp_path, capsys):
    scene = ToyScene(12, 16, seed=5)
    events = simulate_events(scene, np.arange(0, 400_000, 250), threshold_on=0.2, threshold_off=0.2)
    io.write(events, tmp_path / "events.h5")
    jitter = np.random.default_rng(0).integers(-300, 301, 39)
    frame_t = np.arange(5_000, 395_000, 10_000) + jitter  # real frame periods vary
    offset = 3_000
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, t in enumerate(frame_t):
        cv2.imwrite(
            str(folder / f"{i:06d}.png"),
            (np.clip(scene.intensity(t), 0, 1) * 65535).astype(np.uint16),
        )
    (folder / "timestamps.txt").write_text("\n".join(str(t + offset) for t in frame_t) + "\n")
    assert (
        main(["sync", "--events", str(tmp_path / "events.h5"), "--frames", str(folder), "--json"])
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    assert result["method"] == "activity" and abs(result["offset_us"] - offset) < 2_500
    (tmp_path / "triggers.txt").write_text("\n".join(str(t) for t in frame_t[1:]) + "\n")
    assert (
        main(
            [
                "sync",
                "--events",
                str(tmp_path / "events.h5"),
                "--frames",
                str(folder / "timestamps.txt"),
                "--triggers",
                str(tmp_path / "triggers.txt"),
            ]
        )
        == 0
    )
    assert "offset_us 3000.0" in capsys.readouterr().out  # despite the lost first pulse
    assert (
        main(
            [
                "sync",
                "--events",
                str(tmp_path / "events.h5"),
                "--frames",
                str(folder / "timestamps.txt"),
            ]
        )
        == 2
    )
