"""Final weights: safetensors + model card round trip, export under a new name, init_from."""

from __future__ import annotations

import json

import pytest
import torch

from evstereo.config import from_dict
from evstereo.errors import ConfigError, WeightsError
from evstereo.stereo import StereoConfig, build
from evstereo.train import export_weights, load_stereo_weights, save_stereo_weights, train
from evstereo.train.config import TrainConfig
from evstereo.train.export import card_path, read_card
from evstereo.train.model import initial_model
from tests.train.train_helpers import tiny_config, tiny_model

pytestmark = pytest.mark.usefixtures("one_thread")

CARD = {"command": "evstereo train --config x.yaml", "data": {}, "seed": 0, "metrics": {}}


def _net(**changes):
    torch.manual_seed(0)
    return build(from_dict(StereoConfig, tiny_model(**changes))).eval()


def test_round_trip_gives_the_same_net(tmp_path):
    net = _net()
    path = save_stereo_weights(net, tmp_path / "w.safetensors", CARD)
    card = read_card(path)
    assert card["architecture"]["widths"] == [8, 8, 8] and card["parameters"] > 0
    assert card["command"] == CARD["command"] and len(card["sha256"]) == 64
    again = load_stereo_weights(path)
    left, right = torch.rand(1, 1, 32, 32), torch.rand(1, 1, 32, 32)
    with torch.no_grad():
        assert torch.equal(net(left, right).disparity, again(left, right).disparity)


def test_bad_weights_are_named(tmp_path):
    with pytest.raises(ConfigError, match="missing"):
        save_stereo_weights(_net(), tmp_path / "w.safetensors", {"command": "x"})
    with pytest.raises(ConfigError, match=".safetensors"):
        save_stereo_weights(_net(), tmp_path / "w.pt", CARD)
    path = save_stereo_weights(_net(), tmp_path / "w.safetensors", CARD)
    raw = bytearray(path.read_bytes())
    raw[-1] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(WeightsError, match="SHA-256"):
        load_stereo_weights(path)
    with pytest.raises(WeightsError, match="does not exist"):
        load_stereo_weights(tmp_path / "absent.safetensors")
    other = save_stereo_weights(_net(), tmp_path / "o.safetensors", CARD)
    card = json.loads(card_path(other).read_text())
    card["architecture"]["widths"] = [16, 16, 16]
    card.pop("sha256")
    card_path(other).write_text(json.dumps(card))
    with pytest.raises(WeightsError, match="do not fit"):
        load_stereo_weights(other)


def test_a_run_exports_and_ships_its_weights(tiny_data, tmp_path, monkeypatch):
    result = train(
        tiny_config(tiny_data, tmp_path / "run", steps=2, data={"val_dir": str(tiny_data)})
    )
    card = read_card(result.weights)
    assert card["seed"] == 7 and card["mode"] == "supervised" and card["steps"] == 2
    assert card["data"]["train_dir"] == str(tiny_data)
    assert set(card["metrics"]["val"]) >= {"epe", "bad1", "bad3", "bad5"}
    assert card["metrics"]["val"]["epe"] == pytest.approx(result.metrics["epe"])
    shipped = export_weights(result.run_dir, tmp_path / "weights", "stereo-tiny")
    assert shipped.name == "stereo-tiny.safetensors"
    assert read_card(shipped)["weights_file"] == "stereo-tiny.safetensors"
    assert read_card(shipped)["exported_from"] == str(result.run_dir.resolve())  # outside cwd
    monkeypatch.chdir(tmp_path)  # inside the working folder: named relative to it
    again = export_weights(result.run_dir, tmp_path / "weights", "stereo-tiny")
    assert read_card(again)["exported_from"] == "run"
    a, b = load_stereo_weights(result.weights), load_stereo_weights(shipped)
    for key, value in a.state_dict().items():
        assert torch.equal(value, b.state_dict()[key])
    with pytest.raises(ConfigError, match="bare file stem"):
        export_weights(result.run_dir, tmp_path, "a/b")
    with pytest.raises(WeightsError, match="has no model.safetensors"):
        export_weights(tmp_path / "nowhere", tmp_path, "x")


def _init_config(tmp_path, source, **changes):
    data = {"train_dir": str(tmp_path), "right_input": "recon"}
    return from_dict(
        TrainConfig,
        {"data": data, "init_from": {"path": str(source), "split_features": True}, **changes},
    )


def test_init_from_splits_a_shared_net_exactly(tmp_path):
    shared = _net()  # gray-gray, shared features
    path = save_stereo_weights(shared, tmp_path / "pre.safetensors", CARD)
    net, arch, report = initial_model(_init_config(tmp_path, path))
    assert arch.feature_sharing == "modality_specific" and arch.right_modality.kind == "recon"
    assert report.new_tensors == () and report.split_features
    net.eval()
    left, right = torch.rand(1, 1, 32, 32), torch.rand(1, 1, 32, 32)
    with torch.no_grad():
        expected = shared(left, right).disparity
        assert torch.allclose(net(left, right).disparity, expected, atol=1e-5)


def test_init_from_a_gray_net_to_voxels_starts_a_new_stem(tmp_path):
    path = save_stereo_weights(_net(), tmp_path / "pre.safetensors", CARD)
    cfg = from_dict(
        TrainConfig,
        {
            "data": {"train_dir": str(tmp_path), "right_input": "voxel", "num_bins": 5},
            "init_from": {"path": str(path), "split_features": True},
        },
    )
    net, arch, report = initial_model(cfg)
    assert arch.right_modality.channels == 5
    assert report.new_tensors and all(
        k.startswith("features.stems.voxel.") for k in report.new_tensors
    )
    with pytest.raises(ConfigError, match="needs a shared net"):
        specific = save_stereo_weights(
            _net(feature_sharing="modality_specific"), tmp_path / "s.safetensors", CARD
        )
        initial_model(_init_config(tmp_path, specific))
    with pytest.raises(ConfigError, match="do not fit"):
        other = save_stereo_weights(_net(), tmp_path / "o.safetensors", CARD)
        model = tiny_model("recon", 1, widths=[16, 16, 16], feature_sharing="modality_specific")
        initial_model(_init_config(tmp_path, other, model=model))


def test_init_from_a_checkpoint(tiny_data, tmp_path):
    first = train(tiny_config(tiny_data, tmp_path / "pre", steps=1))
    cfg = _init_config(tiny_data, first.run_dir / "checkpoint.pt")
    net, arch, _ = initial_model(cfg)
    source = load_stereo_weights(first.weights)
    assert arch.widths == source.config.widths
    shared_trunk = source.state_dict()["features.trunks.shared.levels.0.0.0.0.weight"]
    assert torch.equal(
        net.state_dict()["features.trunks.recon.levels.0.0.0.0.weight"], shared_trunk
    )
