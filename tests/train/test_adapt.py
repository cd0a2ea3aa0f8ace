"""Tests of self-supervised adaptation (`evstereo adapt`): it runs, reads no ground truth, and
writes a run folder that predict loads."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from evstereo.errors import ConfigError
from evstereo.pipeline import StereoPipeline
from evstereo.sim.moving_image import events_of_moving_image, trajectory
from evstereo.train.adapt import AdaptConfig, AdaptSample, adapt, case_adapter, save_adapted


@functools.cache
def recording(height: int = 48, width: int = 64, disparity: int = 4):
    """A left image and the right events of a smooth texture (no ground truth kept)."""
    rng = np.random.default_rng(5)
    right = cv2.GaussianBlur(rng.random((height, width)).astype(np.float32), (0, 0), 1.5)
    right = (right - right.min()) / (right.max() - right.min()) * 0.8 + 0.1
    left = np.roll(right, disparity, axis=1)
    path = trajectory("pan", height, width, duration_ms=120.0)
    events = events_of_moving_image(right, path, preset="clean", seed=0)
    return left, events, int(path.t_us[-1]) + 1


def test_adapt_then_save_and_load(tmp_path: Path, one_thread: None) -> None:
    left, events, t_end = recording()
    config = AdaptConfig(steps=2, minutes=None, window_scales=(1.0, 0.5), batch_size=1)
    result = adapt("default", [AdaptSample(left, events, t_end)], config, progress=False)
    assert result.steps == 2 and result.pairs == 2 and result.frames == 1
    assert set(result.last_terms) == {"gd", "sm", "cc", "itn", "total"}
    assert result.last_terms["cc"] == 0.0  # gd+sm: the cross terms are off
    source = StereoPipeline.load("default")
    changed = [
        name
        for name, tensor in result.pipeline.net.state_dict().items()
        if not np.array_equal(tensor.numpy(), source.net.state_dict()[name].numpy())
    ]
    assert changed  # the weights moved; the source's own net did not (a copy was trained)
    weights = save_adapted(result, tmp_path / "run", command="evstereo adapt ...")
    assert weights == tmp_path / "run" / "model.safetensors"
    card = json.loads((tmp_path / "run" / "model.json").read_text())
    assert card["adapted_from"]["model"] == "default"
    assert card["mode"] == "self_supervised_adaptation"
    assert card["adaptation"]["ground_truth"] == "none read"
    loaded = StereoPipeline.load(tmp_path / "run")
    d_left, _ = loaded.predict(left, events, t_end_us=t_end)
    expected, _ = result.pipeline.predict(left, events, t_end_us=t_end)
    assert np.allclose(d_left, expected, atol=1e-5)


def test_case_adapter_reads_only_left_events_and_instant(one_thread: None) -> None:
    left, events, t_end = recording()
    adapter = case_adapter("default", AdaptConfig(steps=1, minutes=None, window_scales=(1.0,)))
    # a case without any ground-truth attribute: touching one would raise AttributeError
    case = SimpleNamespace(left=left, events=events, t_end_us=t_end)
    adapted = adapter(case)
    assert adapted.steps == 1
    assert adapted.pipeline.predict(left, events, t_end_us=t_end)[0].shape == left.shape


def test_adapt_cli_reads_no_ground_truth(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, one_thread: None
) -> None:
    from evstereo.cli import main
    from evstereo.events import write

    def forbidden(*args, **kwargs):
        raise AssertionError("adaptation read ground truth")

    import evstereo.data.middlebury as middlebury
    import evstereo.data.synthetic as synthetic

    monkeypatch.setattr(middlebury, "_read_disparity", forbidden)
    monkeypatch.setattr(synthetic, "_plane", forbidden)
    left, events, t_end = recording()
    cv2.imwrite(str(tmp_path / "left.png"), np.rint(left * 255).astype(np.uint8))
    write(events, tmp_path / "events.h5")
    argv = ["adapt", "--left", str(tmp_path / "left.png"), "--events", str(tmp_path / "events.h5")]
    argv += ["--out", str(tmp_path / "run"), "--steps", "1", "--t-end-us", str(t_end)]
    assert main(argv) == 0
    assert (tmp_path / "run" / "model.safetensors").is_file()
    out = tmp_path / "d.npy"
    argv = ["predict", "--left", str(tmp_path / "left.png"), "--events"]
    argv += [str(tmp_path / "events.h5"), "--out", str(out), "--model", str(tmp_path / "run")]
    assert main(argv) == 0
    assert np.load(out).shape == left.shape
    assert "disparity range 0-48 px, trained on 96x128 crops" in capsys.readouterr().err
    assert main([*argv[:-2], "--model", "edge-sgbm"]) == 0  # the classical matcher as a model
    from evstereo.eval.edge_sgbm import EdgeSgbm

    monkeypatch.setattr(
        EdgeSgbm,
        "predict",
        lambda self, im, ev, **kw: (np.full(im.shape[:2], 47.5, np.float32), None),
    )
    assert main([*argv[:-2], "--model", "edge-sgbm"]) == 0
    assert "of the model's largest disparity (48 px)" in capsys.readouterr().err
    frames = tmp_path / "frames"
    frames.mkdir()
    for name in ("a.png", "b.png"):
        cv2.imwrite(str(frames / name), np.rint(left * 255).astype(np.uint8))
    bad = ["adapt", "--left", str(frames), "--events", str(tmp_path / "events.h5")]
    assert main([*bad, "--out", str(tmp_path / "r2")]) == 2  # two images need two instants
    missing = ["adapt", "--left", str(tmp_path / "none.png"), "--events", bad[-1]]
    assert main([*missing, "--out", str(tmp_path / "r3")]) == 2  # no such image


def test_adapt_config_and_sample_errors() -> None:
    with pytest.raises(ConfigError, match="steps"):
        AdaptConfig(steps=0)
    with pytest.raises(ConfigError, match="losses"):
        AdaptConfig(losses="gd")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="at least one"):
        adapt("default", [])
    left, events, _ = recording()
    with pytest.raises(ConfigError, match="no training pair"):
        adapt("default", [AdaptSample(left, events, 10**9)], AdaptConfig(steps=1))
