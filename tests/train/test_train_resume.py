"""Checkpoints: a killed and resumed run ends exactly where an uninterrupted one does; the NaN
guard stops a run and leaves the last good checkpoint untouched."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch

from evstereo.errors import ConfigError, TrainingError
from evstereo.runs.checkpoint import capture_rng_state, restore_rng_state
from evstereo.runs.logging import read_metrics
from evstereo.train import checkpoint_path, load_checkpoint, stereo_steps, train
from tests.train.train_helpers import tiny_config, tiny_model

pytestmark = pytest.mark.usefixtures("one_thread")


class Killed(Exception):
    """Stands for the process dying mid-run."""


def _kill_at(monkeypatch, name: str, call: int) -> None:
    """Make the ``call``-th call (1-based) of ``stereo_steps.<name>`` die."""
    real = getattr(stereo_steps, name)
    count = {"n": 0}

    def dying(*args, **kwargs):
        count["n"] += 1
        if count["n"] == call:
            raise Killed
        return real(*args, **kwargs)

    monkeypatch.setattr(stereo_steps, name, dying)


def _assert_same_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("mode", ["supervised", "self_supervised"])
def test_resumed_run_matches_an_uninterrupted_one(tiny_data, tmp_path, monkeypatch, mode):
    changes = {"steps": 4, "checkpoint_every": 2, "optimizer": {"schedule": "cosine"}}
    if mode == "self_supervised":
        changes.update(
            mode="self_supervised",
            data={"right_input": "voxel"},
            model=tiny_model("voxel", 5, feature_sharing="modality_specific"),
            loss={"ramp_start_step": 1},
        )
        step_name = "self_supervised_step"
    else:
        step_name = "supervised_step"
    straight = train(tiny_config(tiny_data, tmp_path / "straight", **changes))
    reference = load_checkpoint(checkpoint_path(straight.run_dir))

    cfg = tiny_config(tiny_data, tmp_path / "killed", **changes)
    with monkeypatch.context() as m:
        _kill_at(m, step_name, 3)  # dies in step 3, after the checkpoint of step 2
        with pytest.raises(Killed):
            train(cfg)
    assert load_checkpoint(checkpoint_path(cfg.run_dir()))["step"] == 2
    resumed = train(cfg)  # the run folder holds a checkpoint: resumes
    assert resumed.resumed_from == 2
    final = load_checkpoint(checkpoint_path(resumed.run_dir))
    assert final["step"] == 4
    _assert_same_state(final["model"], reference["model"])
    for k, state in reference["optimizer"]["state"].items():
        _assert_same_state(final["optimizer"]["state"][k], state)
    assert final["scheduler"]["last_epoch"] == reference["scheduler"]["last_epoch"] == 4
    assert resumed.last_terms == straight.last_terms
    # the log reads as one run's: each step once
    steps = [r["step"] for r in read_metrics(resumed.run_dir / "metrics.jsonl")]
    assert steps == [1, 2, 3, 4]


def test_checkpoint_contents(tiny_data, tmp_path):
    result = train(tiny_config(tiny_data, tmp_path / "run", steps=2))
    state = torch.load(checkpoint_path(result.run_dir), weights_only=True)
    assert state["format"] == "evstereo-train-checkpoint" and state["step"] == 2
    assert state["config"]["model"]["widths"] == [8, 8, 8]
    assert set(state["rng"][0]) >= {"python", "numpy", "torch"}
    assert state["sampler"]["next_batch"] == 2 and state["sampler"]["world_size"] == 1
    assert "git_revision" in state and "scheduler" in state and state["optimizer"]["state"]


def test_rng_state_round_trip():
    state = capture_rng_state()
    a = (random.random(), np.random.random(), torch.rand(3))  # noqa: NPY002
    restore_rng_state(state)
    b = (random.random(), np.random.random(), torch.rand(3))  # noqa: NPY002
    assert a[0] == b[0] and a[1] == b[1] and torch.equal(a[2], b[2])


def test_resume_refuses_a_changed_recipe_and_a_missing_checkpoint(tiny_data, tmp_path):
    cfg = tiny_config(tiny_data, tmp_path / "run", steps=2)
    train(cfg)
    changed = tiny_config(tiny_data, tmp_path / "run", steps=3, optimizer={"lr": 0.1})
    with pytest.raises(ConfigError, match=r"optimizer\.lr"):
        train(changed)
    with pytest.raises(TrainingError, match="already holds a checkpoint"):
        train(cfg, resume=False)
    with pytest.raises(TrainingError, match="no checkpoint.pt"):
        train(tiny_config(tiny_data, tmp_path / "empty"), resume=True)
    longer = train(tiny_config(tiny_data, tmp_path / "run", steps=3))
    assert longer.resumed_from == 2 and load_checkpoint(checkpoint_path(longer.run_dir))["step"]


def _nan_at(monkeypatch, call: int, where: str) -> None:
    real = stereo_steps.supervised_loss
    count = {"n": 0}

    def poisoned(predictions, gt, *args, **kwargs):
        count["n"] += 1
        loss = real(predictions, gt, *args, **kwargs)
        if count["n"] != call:
            return loss
        if where == "loss":
            return loss * float("nan")
        # finite value, NaN gradient: d/dx 0 * sqrt(x) at x = 0 is 0 * inf
        return loss + 0.0 * torch.sqrt(predictions[-1].sum() * 0.0)

    monkeypatch.setattr(stereo_steps, "supervised_loss", poisoned)


@pytest.mark.parametrize("where", ["loss", "gradient"])
def test_nan_guard_stops_and_keeps_the_last_checkpoint(tiny_data, tmp_path, monkeypatch, where):
    cfg = tiny_config(tiny_data, tmp_path / "run", steps=4, checkpoint_every=2)
    _nan_at(monkeypatch, 3, where)
    ckpt = checkpoint_path(cfg.run_dir())
    with pytest.raises(TrainingError, match=f"non-finite {where} at step 3 of 4") as info:
        train(cfg)
    assert "supervised=" in str(info.value)
    if where == "loss":
        assert "supervised=nan" in str(info.value)
    else:
        assert "parameter(s)" in str(info.value)
    state = load_checkpoint(ckpt)
    assert state["step"] == 2
    assert all(torch.isfinite(v).all() for v in state["model"].values() if v.is_floating_point())
    assert not (cfg.run_dir() / "model.safetensors").exists()
