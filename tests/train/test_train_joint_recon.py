"""Fine-tuning the reconstructor with the stereo net (``data.recon_trainable``): it learns, its
weights are saved beside the net's and named in the card, a resumed run ends where an
uninterrupted one does, and prediction, export and later fine-tuning all use those weights."""

from __future__ import annotations

import shutil

import pytest
import torch

from evstereo.errors import ConfigError, WeightsError
from evstereo.inputs import RightInput
from evstereo.modelcard import read_tensors
from evstereo.pipeline import StereoPipeline
from evstereo.recon.weights import shipped_weights_path
from evstereo.train import checkpoint_path, load_checkpoint, train
from evstereo.train.config import DataConfig, OptimizerConfig
from evstereo.train.export import RECON_WEIGHTS_NAME, export_weights, read_card
from tests.train.test_train_resume import Killed, _assert_same_state, _kill_at
from tests.train.train_helpers import tiny_config, tiny_model

pytestmark = pytest.mark.usefixtures("one_thread")


def _joint(data_dir, out_dir, **changes):
    """A self-supervised run of 4 steps on FireNet reconstructions, FireNet trained too."""
    base = {
        "mode": "self_supervised",
        "data": {"right_input": "recon", "recon": "firenet", "recon_trainable": True},
        "model": tiny_model("recon", 1, feature_sharing="modality_specific"),
        "optimizer": {"lr": 1e-3, "recon_lr": 5e-4, "schedule": "cosine"},
        "loss": {"ramp_start_step": 1},
    }
    for key, value in changes.items():
        base[key] = {**base.get(key, {}), **value} if isinstance(value, dict) else value
    return tiny_config(data_dir, out_dir, **base)


@pytest.fixture(scope="module")
def joint_run(tiny_data, tmp_path_factory):
    return train(_joint(tiny_data, tmp_path_factory.mktemp("joint") / "run"))


def test_config_checks_what_can_be_trained():
    with pytest.raises(ConfigError, match="recon_trainable fine-tunes a learned reconstructor"):
        DataConfig(train_dir="x", right_input="voxel", recon_trainable=True)
    with pytest.raises(ConfigError, match="'filter'"):
        DataConfig(train_dir="x", right_input="recon", recon="filter", recon_trainable=True)
    with pytest.raises(ConfigError, match="recon_lr must be > 0"):
        OptimizerConfig(recon_lr=0.0)


def test_the_reconstructor_learns_and_is_saved_beside_the_net(joint_run):
    shipped, _ = read_tensors(shipped_weights_path("firenet"))
    tuned, recon_card = read_tensors(joint_run.run_dir / RECON_WEIGHTS_NAME)
    assert tuned.keys() == shipped.keys()
    changed = [k for k in tuned if not torch.equal(tuned[k], shipped[k])]
    assert len(changed) == len(tuned)  # every tensor of the reconstructor was updated
    assert recon_card["architecture"]["arch"] == "firenet"
    assert "fine_tuned_with" in recon_card
    card = read_card(joint_run.weights)
    assert card["data"]["recon_weights"] == RECON_WEIGHTS_NAME
    assert card["data"]["recon_trainable"] is True
    checkpoint = load_checkpoint(checkpoint_path(joint_run.run_dir))
    _assert_same_state(checkpoint["reconstructor"], tuned)
    assert [g["initial_lr"] for g in checkpoint["optimizer"]["param_groups"]] == [1e-3, 5e-4]


def test_a_frozen_reconstructor_does_not_change(tiny_data, tmp_path):
    config = _joint(tiny_data, tmp_path / "frozen", data={"recon_trainable": False}, steps=2)
    result = train(config)
    assert "reconstructor" not in load_checkpoint(checkpoint_path(result.run_dir))
    assert not (result.run_dir / RECON_WEIGHTS_NAME).exists()
    assert read_card(result.weights)["data"]["recon_weights"] is None


def test_resumed_joint_run_matches_an_uninterrupted_one(tiny_data, tmp_path, monkeypatch):
    straight = train(_joint(tiny_data, tmp_path / "straight"))
    reference = load_checkpoint(checkpoint_path(straight.run_dir))
    config = _joint(tiny_data, tmp_path / "killed")
    with monkeypatch.context() as m:
        _kill_at(m, "self_supervised_step", 3)
        with pytest.raises(Killed):
            train(config)
    resumed = train(config)
    assert resumed.resumed_from == 2
    final = load_checkpoint(checkpoint_path(resumed.run_dir))
    _assert_same_state(final["model"], reference["model"])
    _assert_same_state(final["reconstructor"], reference["reconstructor"])
    assert resumed.last_terms == straight.last_terms


def test_prediction_and_export_use_the_tuned_reconstructor(joint_run, tmp_path):
    tuned, _ = read_tensors(joint_run.run_dir / RECON_WEIGHTS_NAME)
    pipe = StereoPipeline.load(joint_run.run_dir)
    _assert_same_state(pipe.reconstructor.net.state_dict(), tuned)
    assert pipe.inputs.describe() == "recon:firenet (run/recon.safetensors)"
    target = export_weights(joint_run.run_dir, tmp_path / "shipped", "stereo-joint")
    recon_copy = tmp_path / "shipped" / "stereo-joint.recon.safetensors"
    assert read_card(target)["data"]["recon_weights"] == recon_copy.name
    assert read_card(recon_copy)["weights_file"] == recon_copy.name
    exported = StereoPipeline.load(target)
    _assert_same_state(exported.reconstructor.net.state_dict(), tuned)
    recon_copy.unlink()
    with pytest.raises(WeightsError, match="stereo-joint.recon.safetensors does not exist"):
        StereoPipeline.load(target)
    copy = shutil.copytree(joint_run.run_dir, tmp_path / "copy")
    (copy / RECON_WEIGHTS_NAME).unlink()
    with pytest.raises(WeightsError, match="names its reconstruction weights recon.safetensors"):
        export_weights(copy, tmp_path / "again", "x")


def test_fine_tuning_further_keeps_the_tuned_reconstructor(joint_run, tiny_data, tmp_path):
    config = _joint(
        tiny_data,
        tmp_path / "next",
        data={"recon_trainable": False},
        model=None,
        init_from={"path": str(joint_run.weights)},
        steps=1,
    )
    result = train(config)
    expected = (joint_run.run_dir / RECON_WEIGHTS_NAME).resolve()
    assert result.config.data.recon_weights == expected
    assert read_card(result.weights)["data"]["recon_weights"] == str(expected)
    from_checkpoint = _joint(
        tiny_data,
        tmp_path / "from_checkpoint",
        model=None,
        init_from={"path": str(checkpoint_path(joint_run.run_dir))},
    )
    with pytest.raises(ConfigError, match="start from its model.safetensors"):
        train(from_checkpoint)


def test_the_trainable_input_carries_gradients_only_in_training(joint_run, tiny_data):
    data = DataConfig(
        train_dir=tiny_data, right_input="recon", recon="firenet", recon_trainable=True
    )
    right_input = RightInput.from_config(data, left_channels=1)
    batch = {"left": torch.rand(1, 1, 16, 16), "right_voxel": torch.randn(1, 5, 16, 16)}
    _, right = right_input(batch)
    assert right.requires_grad and right.shape == (1, 1, 16, 16)
    right.mean().backward()
    assert all(p.grad is not None for p in right_input.trainable.parameters())
    with torch.no_grad():
        _, frozen = right_input(batch)
    assert not frozen.requires_grad
    torch.testing.assert_close(frozen, right.detach())
