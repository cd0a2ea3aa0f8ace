"""`evstereo predict-recording`: a folder recording end to end, and one-line errors (exit 2)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from evstereo.cli import main
from evstereo.eval.guided import GuidedMatcher
from evstereo.pipeline import StereoPipeline
from evstereo.stereo.guidance import Guidance
from evstereo.viz import read_disparity_png
from tests.test_recording import FRAME_T, H, W, tiny_run, write_recording

pytestmark = pytest.mark.usefixtures("one_thread")


def test_folder_recording_writes_one_map_per_frame(tmp_path, rng, capsys):
    run = tmp_path / "run"
    tiny_run(run)
    left, events = write_recording(tmp_path, rng)
    out = tmp_path / "out"
    argv = ["predict-recording", "--left", str(left), "--events", str(events)]
    assert main([*argv, "--out", str(out), "--model", str(run), "--preview", "strip"]) == 0
    said = capsys.readouterr()
    assert "4 disparity maps" in said.out and "frames/s after the first" in said.out
    assert "reconstructs" not in said.err  # a voxel-grid model: no reconstructor to run
    maps = sorted(out.glob("*.png"))
    assert [p.name for p in maps] == [*(f"{i:06d}.png" for i in range(4)), "preview.png"]
    assert read_disparity_png(maps[0]).shape == (H, W)
    assert (out / "timestamps.txt").read_text().split() == [str(t) for t in FRAME_T]
    assert main([*argv, "--out", str(out), "--model", str(run)]) == 2
    assert "exists: pass --overwrite" in capsys.readouterr().err
    npy = ["--format", "npy", "--overwrite", "--preview", "none"]
    assert main([*argv, "--out", str(out), "--model", str(run), *npy]) == 0
    assert len(list(out.glob("*.npy"))) == 4 and not list(out.glob("*.png"))
    assert np.load(out / "000000.npy").dtype == np.float32


def test_bad_inputs_print_one_line(tmp_path, rng, capsys):
    run = tmp_path / "run"
    tiny_run(run)
    left, events = write_recording(tmp_path, rng)
    out = ["--out", str(tmp_path / "out"), "--model", str(run)]
    (left / "timestamps.txt").write_text("1\n2\n")
    cases = [
        (["--left", str(left), "--events", str(events)], "holds 2 timestamps for 4 left frames"),
        (["--left", str(left)], "give --left DIR and --events FILE"),
        (["--dsec", str(tmp_path), "--left", str(left)], "--dsec reads the sequence's own"),
        (["--dsec", str(tmp_path)], "is not a DSEC sequence folder"),
    ]
    for args, message in cases:
        assert main(["predict-recording", *args, *out]) == 2, args
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_a_model_with_a_reconstructor_says_what_a_frame_costs(tmp_path, rng, capsys):
    left, events = write_recording(tmp_path, rng)
    argv = ["predict-recording", "--left", str(left), "--events", str(events), "--preview", "none"]
    assert main([*argv, "--out", str(tmp_path / "out"), "--model", "firenet"]) == 0
    err = capsys.readouterr().err
    history = StereoPipeline.load("firenet").inputs.recon_history
    assert f"firenet reconstructs the right view through {history + 1} event windows" in err
    assert "--model voxel" in err and "--stream" in err


def test_stream_keeps_the_reconstructor_state_and_needs_a_reconstructor(
    tmp_path, rng, capsys, monkeypatch
):
    left, events = write_recording(tmp_path, rng)
    argv = ["predict-recording", "--left", str(left), "--events", str(events), "--preview", "none"]
    assert main([*argv, "--out", str(tmp_path / "out"), "--model", "firenet", "--stream"]) == 0
    said = capsys.readouterr()
    assert "4 disparity maps" in said.out and "reconstructs" not in said.err
    # guided: each frame's hints of its own window (random events give SGBM no confident
    # match, so the test hands every frame a strong hint of 6 px and checks it reaches the net)
    calls = []

    def left_guidance(self, left, events, *, t_end_us=None, window_ms=None):
        calls.append(t_end_us)
        return Guidance(torch.full((1, 1, H, W), 6.0), 30.0, 1.0)

    monkeypatch.setattr(GuidedMatcher, "left_guidance", left_guidance)
    for name, model in (("g", "firenet+guided"), ("p", "firenet")):
        out = ["--out", str(tmp_path / name), "--model", model, "--format", "npy", "--stream"]
        assert main([*argv, *out]) == 0
    assert "guided by sgbm-voxel matches" in capsys.readouterr().out
    assert calls == list(FRAME_T)
    for i in range(4):
        g, p = np.load(tmp_path / "g" / f"{i:06d}.npy"), np.load(tmp_path / "p" / f"{i:06d}.npy")
        assert g.shape == p.shape == (H, W)
        assert not np.allclose(g, p)  # the hints reached the net
    run = tmp_path / "run"
    tiny_run(run)
    assert main([*argv, "--out", str(tmp_path / "o2"), "--model", str(run), "--stream"]) == 2
    err = capsys.readouterr().err
    assert "has no reconstructor and already reads one window a frame" in err
    assert not (tmp_path / "o2").exists()
