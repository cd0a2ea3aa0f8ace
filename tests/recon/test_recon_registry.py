"""Tests of the registry, the configs and the YAML files under configs/recon/."""

from __future__ import annotations

from pathlib import Path

import pytest

from evstereo.errors import ConfigError, WeightsError
from evstereo.recon import (
    NAMES,
    E2VIDConfig,
    FilterReconstructor,
    NetReconstructor,
    build,
    config_from_dict,
    load_recon_config,
    make_config,
)

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs" / "recon"


def test_names() -> None:
    assert NAMES == ("e2vid", "filter", "firenet")


def test_unknown_name_lists_known() -> None:
    with pytest.raises(
        ConfigError, match=r"unknown reconstructor 'e2v'; known: \['e2vid', 'filter', 'firenet'\]"
    ):
        build("e2v")


@pytest.mark.parametrize("name", ["e2vid", "firenet"])
def test_pretrained_without_weights_says_how_to_train(name, tmp_path, monkeypatch) -> None:
    import evstereo.recon.weights as weights

    # weights ship with the package: point the lookup at a folder without them
    monkeypatch.setattr(
        weights, "shipped_weights_path", lambda n: tmp_path / f"recon-{n}.safetensors"
    )
    with pytest.raises(WeightsError) as info:
        build(name)
    message = str(info.value)
    assert f"no trained weights for '{name}'" in message
    assert f"evstereo train-recon --config configs/recon/train-{name}.yaml" in message
    assert f"recon-{name}.safetensors" in message
    assert "pretrained=False" in message
    assert isinstance(info.value, OSError)


def test_build_random_and_filter() -> None:
    rec = build("firenet", pretrained=False, base_channels=8)
    assert isinstance(rec, NetReconstructor)
    assert rec.config.base_channels == 8 and rec.num_bins == 5
    assert isinstance(build("filter", cutoff_rad_s=2.0), FilterReconstructor)
    assert build("filter", pretrained=True).config.cutoff_rad_s == 5.0


def test_overrides_are_type_checked() -> None:
    with pytest.raises(ConfigError, match="unknown key"):
        build("e2vid", pretrained=False, channels=3)
    with pytest.raises(ConfigError, match="must be an integer"):
        make_config("firenet", base_channels="8")


def test_config_from_dict_dispatches_on_arch() -> None:
    assert config_from_dict({"arch": "e2vid", "base_channels": 8}) == E2VIDConfig(base_channels=8)
    with pytest.raises(ConfigError, match="'arch' key"):
        config_from_dict({"base_channels": 8})
    with pytest.raises(ConfigError, match="known: \\['e2vid'"):
        config_from_dict({"arch": "unet"})


MODEL_CONFIGS = ("e2vid.yaml", "e2vid-cpu.yaml", "firenet.yaml", "filter.yaml")


@pytest.mark.parametrize("name", MODEL_CONFIGS)
def test_yaml_configs_load(name: str) -> None:
    path = CONFIG_DIR / name
    config = load_recon_config(path)
    assert config.arch in NAMES
    assert path.stem.split("-")[0] == config.arch


def test_yaml_configs_exist_and_override() -> None:
    config = load_recon_config(CONFIG_DIR / "e2vid.yaml", ("recurrent=convgru",))
    assert config.recurrent == "convgru"
    assert load_recon_config(CONFIG_DIR / "e2vid.yaml") == E2VIDConfig()
