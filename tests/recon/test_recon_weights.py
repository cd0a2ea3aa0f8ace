"""Tests of saving and loading reconstruction weights with their model cards."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from evstereo.errors import ConfigError, WeightsError
from evstereo.recon import FireNetConfig, build, build_net, load_weights, save_weights
from evstereo.recon.weights import read_card

CARD = {
    "command": "evstereo train-recon firenet --seed 3",
    "data": "synthetic test data",
    "seed": 3,
    "metrics": {"l1": 0.1},
}


@pytest.mark.parametrize(
    "overrides",
    [
        {"arch": "firenet", "base_channels": 3},
        {"arch": "e2vid", "base_channels": 2, "num_encoders": 2},
    ],
)
def test_round_trip_gives_identical_outputs(tmp_path: Path, overrides) -> None:
    from evstereo.recon import config_from_dict

    torch.manual_seed(0)
    config = config_from_dict(overrides)
    net = build_net(config)
    path = tmp_path / f"recon-{config.arch}.safetensors"
    weights, card_file = save_weights(net, config, path, CARD)
    assert weights == path and card_file == path.with_suffix(".json")
    assert not list(tmp_path.glob("*.part"))  # atomic writes leave no temporary files
    loaded = load_weights(path)
    assert loaded.config == config
    voxel = torch.randn(1, 5, 7, 9)
    with torch.no_grad():
        a, sa = net.eval()(voxel, None)
        b, sb = loaded(voxel, None)
        a2, _ = net(voxel, sa)
        b2, _ = loaded(voxel, sb)
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    torch.testing.assert_close(a2, b2, rtol=0, atol=0)
    card = read_card(path)
    assert card["command"] == CARD["command"] and card["seed"] == 3
    assert card["architecture"]["arch"] == config.arch
    assert card["parameters"] == net.num_parameters()
    # build() loads an explicit weights file and keeps agreeing overrides
    rec = build(config.arch, weights=path)
    torch.testing.assert_close(rec.step(voxel), a, rtol=0, atol=0)
    with pytest.raises(WeightsError, match="contradict"):
        build(config.arch, weights=path, num_bins=3)


def test_card_must_be_complete(tmp_path: Path) -> None:
    config = FireNetConfig(base_channels=2)
    with pytest.raises(ConfigError, match="missing \\['metrics'\\]"):
        save_weights(build_net(config), config, tmp_path / "a.safetensors", {
            k: v for k, v in CARD.items() if k != "metrics"
        })  # fmt: skip
    with pytest.raises(ConfigError, match="does not match"):
        save_weights(build_net(config), FireNetConfig(), tmp_path / "a.safetensors", CARD)


def test_load_errors(tmp_path: Path) -> None:
    with pytest.raises(WeightsError, match="does not exist"):
        load_weights(tmp_path / "none.safetensors")
    config = FireNetConfig(base_channels=2)
    path = tmp_path / "w.safetensors"
    save_weights(build_net(config), config, path, CARD)
    card = json.loads(path.with_suffix(".json").read_text())
    card["architecture"]["base_channels"] = 4
    path.with_suffix(".json").write_text(json.dumps({**card, "sha256": None}))
    with pytest.raises(WeightsError, match="do not fit"):
        load_weights(path)
    path.with_suffix(".json").write_text(json.dumps({**card, "sha256": "0" * 64}))
    with pytest.raises(WeightsError, match="SHA-256"):
        load_weights(path)
    path.with_suffix(".json").unlink()
    with pytest.raises(WeightsError, match="model card .* is missing"):
        load_weights(path)
