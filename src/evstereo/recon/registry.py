"""The registry of reconstructors: names, config classes, builders."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from evstereo.config import from_dict, load_config, read_yaml, to_dict
from evstereo.errors import ConfigError, WeightsError
from evstereo.recon.base import NetReconstructor, ReconNet, Reconstructor
from evstereo.recon.e2vid import E2VID, E2VIDConfig
from evstereo.recon.filter import FilterConfig, FilterReconstructor
from evstereo.recon.firenet import FireNet, FireNetConfig

ReconConfig = E2VIDConfig | FireNetConfig | FilterConfig

CONFIGS: dict[str, type] = {"e2vid": E2VIDConfig, "filter": FilterConfig, "firenet": FireNetConfig}
"""Registry name -> config dataclass."""

_NETS: dict[str, type[ReconNet]] = {"e2vid": E2VID, "firenet": FireNet}

NAMES: tuple[str, ...] = tuple(sorted(CONFIGS))
"""The known reconstructor names."""


def _check_name(name: str) -> str:
    if name not in CONFIGS:
        raise ValueError(f"unknown reconstructor {name!r}; known: {', '.join(NAMES)}")
    return name


def make_config(name: str, **overrides: Any) -> ReconConfig:
    """The default config of ``name`` with fields replaced (type-checked).

    Raises:
        ValueError: an unknown name.
        ConfigError: an unknown field or a value of the wrong type.

    Examples:
        >>> make_config("firenet", base_channels=8).base_channels
        8
    """
    cls = CONFIGS[_check_name(name)]
    return from_dict(cls, {**to_dict(cls()), **overrides}, where=name)


def config_from_dict(data: Mapping[str, Any]) -> ReconConfig:
    """A config from a mapping whose ``arch`` key names the reconstructor.

    Raises:
        ConfigError: no ``arch`` key, or bad fields.
        ValueError: an unknown ``arch``.
    """
    if "arch" not in data:
        raise ConfigError(f"a reconstruction config needs an 'arch' key (one of {list(NAMES)})")
    cls = CONFIGS[_check_name(str(data["arch"]))]
    return from_dict(cls, data, where=str(data["arch"]))


def load_recon_config(path: str | Path, overrides: tuple[str, ...] = ()) -> ReconConfig:
    """A config from a YAML file under ``configs/recon/`` (its ``arch`` key picks the class),
    with dotted ``key=value`` overrides."""
    arch = read_yaml(path).get("arch")
    if arch is None:
        raise ConfigError(f"{path} needs an 'arch' key (one of {list(NAMES)})")
    return load_config(CONFIGS[_check_name(str(arch))], path, overrides)


def build_net(config: E2VIDConfig | FireNetConfig) -> ReconNet:
    """A freshly initialised net (random weights) for a learned architecture's config."""
    if config.arch not in _NETS:
        raise ValueError(f"{config.arch!r} is not a learned net; learned: {sorted(_NETS)}")
    return _NETS[config.arch](config=config)


def from_config(
    config: ReconConfig,
    *,
    weights: str | Path | None = None,
    device: str | torch.device = "cpu",
    precision: str = "float32",
) -> Reconstructor:
    """The reconstructor of a config, with random weights or those of a ``.safetensors`` file.

    ``precision`` is :class:`NetReconstructor`'s (``"float32"`` or ``"bfloat16"``); the filter
    ignores it.

    Raises:
        WeightsError: ``weights`` does not load, or its card's architecture differs from
            ``config``.
    """
    if isinstance(config, FilterConfig):
        return FilterReconstructor(config)
    if weights is None:
        return NetReconstructor(config.arch, build_net(config), device=device, precision=precision)
    from evstereo.recon.weights import load_weights

    net = load_weights(weights)
    if net.config != config:
        raise WeightsError(
            f"the weights {weights} are for {net.config}, not the requested {config}"
        )
    return NetReconstructor(config.arch, net, device=device, precision=precision)


def build(
    name: str,
    pretrained: bool = True,
    *,
    device: str | torch.device = "cpu",
    weights: str | Path | None = None,
    precision: str = "float32",
    **overrides: Any,
) -> Reconstructor:
    """Build the reconstructor ``name`` ("e2vid", "firenet" or "filter").

    Args:
        name: registry name.
        pretrained: load the shipped weights (``src/evstereo/weights/recon-<name>.safetensors``)
            or, when false, start from random weights. Ignored by ``"filter"``.
        device: where the net runs.
        weights: a ``.safetensors`` file to load instead of the shipped one.
        precision: ``"float32"`` or ``"bfloat16"`` (:class:`NetReconstructor`; several times
            faster on CPUs with AVX-512 BF16 or AMX). Ignored by ``"filter"``.
        **overrides: config fields to change (with ``pretrained``, they must agree with the
            weights' card).

    Raises:
        ValueError: an unknown name (the message lists the known ones).
        ConfigError: an unknown config field or a bad value.
        WeightsError: no shipped weights (the message says how to train them), weights that
            do not load, or overrides that contradict the weights.

    Examples:
        >>> rec = build("firenet", pretrained=False)
        >>> rec.net.num_parameters()
        37777
        >>> build("filter").config.contrast
        0.2
    """
    from evstereo.recon.weights import TRAIN_HINT, load_weights, shipped_weights_path

    _check_name(name)
    if name == "filter":
        return FilterReconstructor(make_config(name, **overrides))
    if weights is None and not pretrained:
        return from_config(make_config(name, **overrides), device=device, precision=precision)
    path = Path(weights) if weights is not None else shipped_weights_path(name)
    if weights is None and not path.is_file():
        raise WeightsError(
            f"no trained weights for {name!r} ship with this copy of evstereo (expected "
            f"{path}); " + TRAIN_HINT.format(name=name)
        )
    net = load_weights(path)
    if net.config.arch != name:
        raise WeightsError(f"the weights {path} are for {net.config.arch!r}, not {name!r}")
    wanted = make_config(name, **{**to_dict(net.config), **overrides})
    if wanted != net.config:
        raise WeightsError(
            f"overrides {overrides} contradict the architecture of the weights {path} "
            f"({net.config}); drop them or build with pretrained=False"
        )
    return NetReconstructor(name, net, device=device, precision=precision)
