"""Tests of self-supervised adaptation (`evstereo adapt`): it runs, reads no ground truth, and
writes a run folder that predict loads."""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import torch

from evstereo.errors import ConfigError
from evstereo.pipeline import StereoPipeline
from evstereo.sim.moving_image import events_of_moving_image, trajectory
from evstereo.train.adapt import (
    AdaptConfig,
    AdaptSample,
    adapt,
    case_adapter,
    labels_near,
    proxy_loss,
    proxy_matcher,
    save_adapted,
    training_pairs,
)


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
    assert set(result.last_terms) == {"gd", "sm", "cc", "itn", "proxy", "total"}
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
    assert main([*argv, "--proxy", "sgbm"]) == 2  # an unknown proxy: a clear error, no run
    assert not (tmp_path / "run").exists()
    proxy = ["--proxy", "sgbm-voxel", "--proxy-weight", "0.5", "--proxy-agreement-px", "2"]
    proxy += ["--proxy-net-agreement-px", "3"]
    assert main([*argv, *proxy]) == 0
    assert (tmp_path / "run" / "model.safetensors").is_file()
    card = json.loads((tmp_path / "run" / "model.json").read_text())
    assert card["adaptation"]["proxy"] == "sgbm-voxel"
    assert card["adaptation"]["proxy_weight"] == 0.5
    assert card["adaptation"]["proxy_agreement_px"] == 2.0
    assert card["adaptation"]["proxy_net_agreement_px"] == 3.0
    assert "proxy" in card["metrics"]["adapt_last_step"]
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


def test_cli_defaults_are_the_configs() -> None:
    import inspect

    from evstereo.cli.adapt import adapt_command, parse_agreement

    params = inspect.signature(adapt_command).parameters
    defaults = AdaptConfig()
    assert params["proxy"].default == defaults.proxy == "sgbm-voxel"
    assert params["proxy_weight"].default == defaults.proxy_weight
    assert parse_agreement(params["proxy_agreement_px"].default) == defaults.proxy_agreement_px
    net_agreement = parse_agreement(params["proxy_net_agreement_px"].default)
    assert net_agreement == defaults.proxy_net_agreement_px
    with pytest.raises(ConfigError, match="--proxy-net-agreement-px expects"):
        parse_agreement("-2", "--proxy-net-agreement-px")
    assert parse_agreement("off") is None and parse_agreement("0.5") == 0.5
    with pytest.raises(ConfigError, match="pixels >= 0 or off"):
        parse_agreement("wide")
    with pytest.raises(ConfigError, match="pixels >= 0 or off"):
        parse_agreement("-1")
    assert params["lr"].default == defaults.lr and params["steps"].default == defaults.steps


def test_proxy_config_errors() -> None:
    with pytest.raises(ConfigError, match="proxy must be one of"):
        AdaptConfig(proxy="sgbm")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="proxy_weight"):
        AdaptConfig(proxy="sgbm-voxel", proxy_weight=-1.0)
    assert proxy_matcher("none") is None
    assert proxy_matcher("edge-sgbm").fill is False  # holes stay NaN: no label there
    assert proxy_matcher("sgbm-voxel").fill is False
    assert proxy_matcher("sgbm-voxel", 192).max_disp_px == 192  # a paper-scale net's range
    assert proxy_matcher("edge-sgbm", 96).max_disp_px == 96


def test_proxy_loss_counts_finite_labels_only() -> None:
    import torch

    labels = torch.tensor([[[[2.0, float("nan")], [4.0, float("nan")]]]])
    disparity = torch.tensor([[[[2.0, 100.0], [1.0, -50.0]]]], requires_grad=True)
    value = proxy_loss(disparity, labels)
    assert value.item() == pytest.approx((0.0 + 2.5) / 2)  # smooth L1: |3| - 0.5
    value.backward()
    assert disparity.grad[0, 0, 0, 1] == 0 and disparity.grad[0, 0, 1, 1] == 0
    empty = torch.full((1, 1, 2, 2), float("nan"))
    assert proxy_loss(disparity, empty).item() == 0.0


def test_adapt_with_proxy_labels(one_thread: None) -> None:
    left, events, t_end = recording()
    pipe = StereoPipeline.load("default")
    pairs = training_pairs(pipe, [AdaptSample(left, events, t_end)], (1.0,), "sgbm-voxel")
    labels = pairs[0].proxy
    assert labels is not None and labels.shape == (1, 1, *left.shape)
    found = labels[torch.isfinite(labels)]
    assert 0 < found.numel() < labels.numel()  # sparse: only the confident matches
    assert float(found.median()) == pytest.approx(4.0, abs=1.0)  # the recording's disparity
    config = AdaptConfig(steps=2, minutes=None, window_scales=(1.0,), batch_size=1,
                         proxy="sgbm-voxel", proxy_weight=1.0, crop=(32, 48))  # fmt: skip
    result = adapt(pipe, [AdaptSample(left, events, t_end)], config, progress=False)
    assert set(result.last_terms) == {"gd", "sm", "cc", "itn", "proxy", "total"}
    once = result.first_terms
    assert once["proxy"] > 0
    heavier = dataclasses.replace(config, proxy_weight=3.0, steps=1)
    thrice = adapt(pipe, [AdaptSample(left, events, t_end)], heavier, progress=False).first_terms
    # same seed, same first batch: the weight scales the proxy term and nothing else
    assert thrice["proxy"] == pytest.approx(once["proxy"], rel=1e-5)
    assert thrice["total"] - 3 * thrice["proxy"] == pytest.approx(
        once["total"] - once["proxy"], rel=1e-5
    )
    no_proxy = adapt(pipe, [AdaptSample(left, events, t_end)],
                     AdaptConfig(steps=1, minutes=None, window_scales=(1.0,), batch_size=1,
                                 proxy="none"),
                     progress=False)  # fmt: skip
    assert "proxy" not in no_proxy.last_terms


def test_agreeing_labels_keep_the_median_where_all_windows_agree() -> None:
    from evstereo.train.adapt import agreeing_labels

    nan = np.nan
    windows = [
        np.array([[2.0, 5.0, nan, 1.0]]),
        np.array([[2.4, 7.0, 3.0, 1.0]]),
        np.array([[2.2, 5.0, 3.0, 2.0]]),
    ]
    out = agreeing_labels(windows, 1.0)
    assert out.dtype == np.float32 and out.shape == (1, 4)
    assert out[0, 0] == pytest.approx(2.2)  # spread 0.4: kept, the median
    assert np.isnan(out[0, 1]) and np.isnan(out[0, 2])  # spread 2; one window found none
    assert out[0, 3] == pytest.approx(1.0)  # spread exactly the tolerance: kept
    assert np.isnan(agreeing_labels(windows, 0.5)[0, 3])
    with pytest.raises(ConfigError, match="proxy_agreement_px"):
        AdaptConfig(proxy_agreement_px=-1.0)
    with pytest.raises(ConfigError, match="proxy_net_agreement_px must be >= 0"):
        AdaptConfig(proxy_net_agreement_px=-0.5)


def test_labels_near_keeps_only_labels_close_to_the_reference() -> None:
    labels = torch.tensor([[[[1.0, 5.0, float("nan"), 2.0]]]])
    reference = torch.tensor([[[[1.5, 2.0, 3.0, 4.0]]]])
    out = labels_near(labels, reference, 2.0)
    assert out.shape == labels.shape
    assert out[0, 0, 0, 0] == 1.0 and out[0, 0, 0, 3] == 2.0  # 0.5 and exactly 2 px away
    assert torch.isnan(out[0, 0, 0, 1]) and torch.isnan(out[0, 0, 0, 2])  # 3 px off; no label
    assert torch.isnan(labels_near(labels, reference, 1.0)[0, 0, 0, 3])


def test_net_agreement_keeps_a_subset_near_the_models_prediction(one_thread) -> None:
    left, events, t_end = recording()
    pipe = StereoPipeline.load("default")
    sample = [AdaptSample(left, events, t_end)]
    own = training_pairs(pipe, sample, (1.0,), "sgbm-voxel")
    near = training_pairs(pipe, sample, (1.0,), "sgbm-voxel", net_agreement_px=1.0)
    assert len(near) == len(own) == 1
    kept = torch.isfinite(near[0].proxy)
    assert 0 < int(kept.sum()) < int(torch.isfinite(own[0].proxy).sum())
    assert torch.equal(near[0].proxy[kept], own[0].proxy[kept])  # a subset, values unchanged
    prediction = pipe.left_disparity(near[0].left, near[0].right)
    assert float((near[0].proxy[kept] - prediction[kept]).abs().max()) <= 1.0


def test_agreement_gives_every_window_of_a_frame_the_same_sparser_labels(one_thread) -> None:
    left, events, t_end = recording()
    pipe = StereoPipeline.load("default")
    sample = [AdaptSample(left, events, t_end)]
    own = training_pairs(pipe, sample, (0.8, 1.0, 1.2), "sgbm-voxel")
    agreed = training_pairs(pipe, sample, (0.8, 1.0, 1.2), "sgbm-voxel", agreement_px=1.0)
    assert len(agreed) == len(own) == 3
    first = agreed[0].proxy
    assert all(torch.equal(p.proxy.isnan(), first.isnan()) for p in agreed)
    kept = int(torch.isfinite(first).sum())
    assert 0 < kept <= min(int(torch.isfinite(p.proxy).sum()) for p in own)
