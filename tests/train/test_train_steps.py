"""The two modes: supervised training lowers its loss; self-supervised training runs all four
terms, spends passes only on terms with a non-zero weight, and never sees ground truth."""

from __future__ import annotations

import math

import pytest
import torch

from evstereo.data.synthetic import GROUND_TRUTH_KEYS
from evstereo.errors import TrainingError, WeightsError
from evstereo.inputs import RightInput
from evstereo.losses import LossConfig, SelfSupervisedLoss
from evstereo.runs.logging import read_metrics
from evstereo.stereo import build
from evstereo.train import stereo_steps, train
from evstereo.train.config import DataConfig
from tests.train.train_helpers import tiny_config, tiny_model

pytestmark = pytest.mark.usefixtures("one_thread")


def _terms(run_dir):
    return [r for r in read_metrics(run_dir / "metrics.jsonl") if r["kind"] == "train"]


def test_supervised_run_lowers_the_loss(tiny_data, tmp_path):
    # one frame per sequence: every step sees the same two samples, so the loss must fall
    cfg = tiny_config(
        tiny_data,
        tmp_path / "run",
        data={"frames": [-1], "crop": None},
        steps=8,
        checkpoint_every=8,
        optimizer={"lr": 3e-3},
    )
    result = train(cfg)
    losses = [r["supervised"] for r in _terms(result.run_dir)]
    assert len(losses) == 8 and all(math.isfinite(v) for v in losses)
    assert losses[-1] < 0.7 * losses[0], losses
    assert result.last_terms["total"] == pytest.approx(losses[-1])
    assert (result.run_dir / "config.yaml").is_file() and result.weights.is_file()


def _self_supervised(tiny_data, tmp_path, loss, steps=2, **changes):
    return tiny_config(
        tiny_data,
        tmp_path / "run",
        mode="self_supervised",
        data={"right_input": "voxel"},
        model=tiny_model("voxel", 5, feature_sharing="modality_specific"),
        loss=loss,
        steps=steps,
        checkpoint_every=steps,
        **changes,
    )


def test_self_supervised_runs_all_four_terms_without_ground_truth(tiny_data, tmp_path, monkeypatch):
    seen_keys: list[set[str]] = []
    calls: list[str] = []
    step_fn = stereo_steps.self_supervised_step
    forward = stereo_steps.StereoCaller.forward

    def spy_step(net, left, right, batch, loss, **kw):
        seen_keys.append(set(batch))
        return step_fn(net, left, right, batch, loss, **kw)

    def spy_forward(self, what, *args, **kw):
        calls.append(what)
        return forward(self, what, *args, **kw)

    monkeypatch.setattr(stereo_steps, "self_supervised_step", spy_step)
    monkeypatch.setattr(stereo_steps.StereoCaller, "forward", spy_forward)
    # L_cc and L_itn switch on at step index 1: step 1 makes 1 call (predict_both), step 2 four
    loss = {"ramp_start_step": 1, "weight_cc": 0.025, "weight_itn": 0.005}
    result = train(_self_supervised(tiny_data, tmp_path, loss))
    assert calls == ["both", "both", "both", "pyramid", "pyramid"]
    assert len(seen_keys) == 2
    for keys in seen_keys:
        assert not keys & set(GROUND_TRUTH_KEYS), keys
        assert {"left", "right_voxel"} <= keys
    first, second = _terms(result.run_dir)
    assert first["cc"] == 0.0 and first["itn"] == 0.0
    for term in ("gd", "sm", "cc", "itn"):
        assert math.isfinite(second[term]) and second[term] > 0, (term, second)
    expected = second["gd"] + 0.1 * second["sm"] + 0.025 * second["cc"] + 0.005 * second["itn"]
    assert second["total"] == pytest.approx(expected, rel=1e-5)


def test_self_supervised_step_refuses_ground_truth():
    net = stereo_steps.StereoCaller(build_tiny())
    batch = {"left": torch.rand(1, 1, 16, 16), "disparity_left": torch.zeros(1, 1, 16, 16)}
    with pytest.raises(TrainingError, match="ground truth"):
        stereo_steps.self_supervised_step(
            net,
            batch["left"],
            torch.rand(1, 5, 16, 16),
            batch,
            SelfSupervisedLoss(LossConfig()),
            step=0,
            left_kind="image",
            right_kind="voxel",
        )


def build_tiny():
    from evstereo.config import from_dict
    from evstereo.stereo import StereoConfig

    return build(from_dict(StereoConfig, tiny_model("voxel", 5)))


def test_forward_pass_count():
    loss = SelfSupervisedLoss(LossConfig(ramp_start_step=10, ramp_steps=5))
    assert [stereo_steps.forward_passes(loss, s) for s in (0, 10, 11)] == [2, 2, 6]
    only_cc = SelfSupervisedLoss(LossConfig(weight_itn=0.0))
    assert stereo_steps.forward_passes(only_cc, 0) == 4


def test_recon_input_runs_the_reconstructor(tiny_data):
    data = DataConfig(
        train_dir=tiny_data, right_input="recon", recon="firenet", recon_pretrained=False
    )
    right_input = RightInput.from_config(data, left_channels=1)
    batch = {"left": torch.rand(2, 1, 32, 48), "right_voxel": torch.randn(2, 5, 32, 48)}
    left, right = right_input(batch)
    assert left.shape == (2, 1, 32, 48) and right.shape == (2, 1, 32, 48)
    assert float(right.min()) >= 0 and float(right.max()) <= 1
    # the same voxel gives the same image: each batch starts from a zero state
    _, again = right_input(batch)
    assert torch.equal(right, again)


def test_recon_without_shipped_weights_says_so(tiny_data, monkeypatch, tmp_path):
    import evstereo.recon.weights as recon_weights

    monkeypatch.setattr(
        recon_weights, "shipped_weights_path", lambda name: tmp_path / f"recon-{name}.safetensors"
    )
    data = DataConfig(train_dir=tiny_data, right_input="recon", recon="e2vid")
    with pytest.raises(WeightsError, match="e2vid"):
        RightInput.from_config(data, left_channels=1)


def test_guided_training_guides_the_steps_own_pair_only(tiny_data, tmp_path, monkeypatch):
    from evstereo.errors import ConfigError
    from evstereo.stereo import StereoNet
    from evstereo.train.config import GuidanceConfig

    guided: list[bool] = []
    forward = StereoNet.forward

    def spy_forward(self, left, right, **kw):
        guided.append(kw.get("guidance") is not None)
        return forward(self, left, right, **kw)

    monkeypatch.setattr(StereoNet, "forward", spy_forward)
    loss = {"ramp_start_step": 0, "weight_cc": 0.025, "weight_itn": 0.005}
    result = train(_self_supervised(tiny_data, tmp_path, loss, steps=1,
                                    guidance={"strength": 3.0, "width": 2.0}))  # fmt: skip
    # predict_both on the step's pair: two guided passes; L_cc's two and L_itn's two: unguided
    assert guided == [True, True, False, False, False, False]
    (terms,) = _terms(result.run_dir)
    assert math.isfinite(terms["total"])
    with pytest.raises(ConfigError, match=r"guidance.strength must be >= 0"):
        GuidanceConfig(strength=-1.0)
    with pytest.raises(ConfigError, match=r"guidance.hint_block_px must be odd"):
        GuidanceConfig(hint_block_px=4)
    with pytest.raises(ConfigError, match="guidance needs event windows"):
        tiny_config(tiny_data, tmp_path / "gray", guidance={"strength": 1.0})
