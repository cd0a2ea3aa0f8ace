"""Configs, presets, YAML files, the registry and parameter counts."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from evstereo.config import load_config
from evstereo.errors import ConfigError
from evstereo.stereo import (
    AANet,
    DeepPruner,
    Modality,
    StereoConfig,
    build,
    build_from_name,
    config_from_name,
    known_nets,
    preset,
)
from evstereo.stereo.config import PRESETS, stride_factors

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "stereo"


@pytest.mark.parametrize(("name", "size"), sorted(PRESETS))
def test_yaml_matches_preset(name: str, size: str) -> None:
    assert load_config(StereoConfig, CONFIGS / f"{name}-{size}.yaml") == preset(name, size)


def test_yaml_overrides() -> None:
    config = load_config(
        StereoConfig, CONFIGS / "aanet-cpu.yaml", ["right_modality.kind=voxel", "max_disp_px=64"]
    )
    assert config.right_modality == Modality("voxel", 1)
    assert config.max_disp_px == 64


def test_registry() -> None:
    assert known_nets() == ["aanet", "deeppruner"]
    assert isinstance(build(preset("aanet", "cpu")), AANet)
    assert isinstance(build_from_name("deeppruner", size="cpu"), DeepPruner)
    with pytest.raises(ValueError, match=r"unknown stereo net 'gcnet'.*\['aanet', 'deeppruner'\]"):
        build_from_name("gcnet")
    with pytest.raises(
        ConfigError, match=r"unknown stereo net 'psmnet'; known: \['aanet', 'deeppruner'\]"
    ):
        build(dataclasses.replace(preset("aanet"), name="psmnet"))
    with pytest.raises(ConfigError, match=r"unknown size 'huge'.*\['cpu', 'paper'\]"):
        build_from_name("aanet", size="huge")
    with pytest.raises(TypeError, match="StereoConfig"):
        build({"name": "aanet"})  # type: ignore[arg-type]


def test_overrides_merge_nested_sections() -> None:
    config = config_from_name(
        "aanet",
        "cpu",
        feature_sharing="shared",
        right_modality=Modality("voxel", 5),
        aanet={"num_fusions": 2, "num_deformable": 1},
    )
    assert config.feature_sharing == "shared"
    assert config.right_modality == Modality("voxel", 5)
    assert config.aanet.num_fusions == 2
    assert config.aanet.deformable_groups == preset("aanet").aanet.deformable_groups
    with pytest.raises(ConfigError, match="unknown key"):
        config_from_name("aanet", "cpu", widthz=(1, 2, 3))
    with pytest.raises(ConfigError, match="must be one of"):
        config_from_name("aanet", "cpu", feature_sharing="partly")


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"max_disp_px": 1}, "max_disp_px must be >= 2"),
        ({"scales": (4, 12, 16)}, "successive scales must double"),
        ({"scales": (5, 10, 20)}, "product of 2s and 3s"),
        ({"widths": (8, 8)}, "one entry per scale"),
        ({"refinement_scales": (1, 2)}, "must not increase"),
        ({"refinement_scales": (8,)}, "must not increase"),
        ({"temperature_init": 0.0}, "temperature_init"),
        (
            {"left_modality": Modality("image", 3), "right_modality": Modality("image", 1)},
            "different channel counts",
        ),
        ({"name": "deeppruner", "scales": (8, 16, 32)}, "mode 'best' works at 1/4"),
        ({"aanet": preset("aanet").aanet.__class__(num_fusions=1, num_deformable=2)}, "num_def"),
    ],
)
def test_invalid_configs(changes: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        dataclasses.replace(preset("aanet"), **changes)


def test_modality_validation() -> None:
    with pytest.raises(ConfigError, match="channels must be >= 1"):
        Modality("voxel", 0)


def test_stride_factors() -> None:
    assert stride_factors(12) == [3, 2, 2]
    assert stride_factors(4) == [2, 2]


@pytest.mark.parametrize(
    ("name", "size", "sharing", "low", "high"),
    [
        ("aanet", "cpu", "shared", 150_000, 400_000),
        ("aanet", "cpu", "modality_specific", 150_000, 400_000),
        ("deeppruner", "cpu", "shared", 150_000, 400_000),
        ("deeppruner", "cpu", "modality_specific", 150_000, 400_000),
        ("aanet", "paper", "shared", 3_400_000, 4_400_000),  # AANet: 3.9M
    ],
)
def test_parameter_counts(name: str, size: str, sharing: str, low: int, high: int) -> None:
    net = build_from_name(name, size=size, feature_sharing=sharing)
    assert low <= net.num_parameters() <= high
