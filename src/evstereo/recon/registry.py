"""The registry of reconstructors: names, config classes, builders.

A new reconstructor is one file (its config dataclass with an ``arch`` field, and its
:class:`ReconNet`, or a :class:`Reconstructor` for a non-learned one) plus one
:func:`register_reconstructor` call in ``evstereo/recon/__init__.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from evstereo.config import from_dict, load_config, read_yaml, to_dict
from evstereo.errors import ConfigError, WeightsError
from evstereo.recon import weights as recon_weights
from evstereo.recon.base import NetReconstructor, ReconNet, Reconstructor
from evstereo.recon.e2vid import E2VIDConfig
from evstereo.recon.filter import FilterConfig
from evstereo.recon.firenet import FireNetConfig
from evstereo.recon.weights import TRAIN_HINT, load_weights
from evstereo.registry import Registry

ReconConfig = E2VIDConfig | FireNetConfig | FilterConfig


@dataclass(frozen=True)
class ReconEntry:
    """One registered reconstructor.

    Attributes:
        config: its frozen config dataclass (with an ``arch`` field holding the name).
        net: the :class:`ReconNet` of a learned reconstructor (run by
            :class:`NetReconstructor`), or None.
        reconstructor: for a non-learned one, ``reconstructor(config) -> Reconstructor``.
    """

    config: type
    net: type[ReconNet] | None = None
    reconstructor: Callable[[Any], Reconstructor] | None = None


RECONSTRUCTORS: Registry[ReconEntry] = Registry("reconstructor")
"""Registry name -> :class:`ReconEntry`."""


def register_reconstructor(
    name: str,
    config: type,
    *,
    net: type[ReconNet] | None = None,
    reconstructor: Callable[[Any], Reconstructor] | None = None,
) -> ReconEntry:
    """Register a reconstructor: a learned one by its ``net`` class, or a non-learned one by
    a ``reconstructor(config)`` factory (exactly one of the two).

    Raises:
        ConfigError: the name is taken, or not exactly one of ``net`` and ``reconstructor``.
    """
    if (net is None) == (reconstructor is None):
        raise ConfigError(f"register {name!r} with exactly one of net= and reconstructor=")
    return RECONSTRUCTORS.register(name, ReconEntry(config, net, reconstructor))


def known_reconstructors() -> tuple[str, ...]:
    """The registered reconstructor names, sorted."""
    return tuple(RECONSTRUCTORS.names())


def learned_reconstructors() -> tuple[str, ...]:
    """The registered names of learned reconstructors (with a net), sorted."""
    return tuple(n for n in RECONSTRUCTORS.names() if RECONSTRUCTORS.get(n).net is not None)


def __getattr__(name: str) -> Any:
    """``NAMES`` and ``CONFIGS``: the registered names and their config classes, as of now."""
    if name == "NAMES":
        return known_reconstructors()
    if name == "CONFIGS":
        return {n: RECONSTRUCTORS.get(n).config for n in RECONSTRUCTORS.names()}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _entry(name: str) -> ReconEntry:
    return RECONSTRUCTORS.get(name)


def make_config(name: str, **overrides: Any) -> ReconConfig:
    """The default config of ``name`` with fields replaced (type-checked).

    Raises:
        ConfigError: an unknown name (listing the known ones), an unknown field or a value
            of the wrong type.

    Examples:
        >>> make_config("firenet", base_channels=8).base_channels
        8
    """
    cls = _entry(name).config
    return from_dict(cls, {**to_dict(cls()), **overrides}, where=name)


def config_from_dict(data: Mapping[str, Any]) -> ReconConfig:
    """A config from a mapping whose ``arch`` key names the reconstructor.

    Raises:
        ConfigError: no ``arch`` key, an unknown ``arch``, or bad fields.
    """
    if "arch" not in data:
        raise ConfigError(
            f"a reconstruction config needs an 'arch' key (one of {list(known_reconstructors())})"
        )
    cls = _entry(str(data["arch"])).config
    return from_dict(cls, data, where=str(data["arch"]))


def load_recon_config(path: str | Path, overrides: tuple[str, ...] = ()) -> ReconConfig:
    """A config from a YAML file under ``configs/recon/`` (its ``arch`` key picks the class),
    with dotted ``key=value`` overrides."""
    arch = read_yaml(path).get("arch")
    if arch is None:
        raise ConfigError(f"{path} needs an 'arch' key (one of {list(known_reconstructors())})")
    return load_config(_entry(str(arch)).config, path, overrides)


def build_net(config: E2VIDConfig | FireNetConfig) -> ReconNet:
    """A freshly initialised net (random weights) for a learned architecture's config.

    Raises:
        ConfigError: the config's ``arch`` is not a learned reconstructor.
    """
    net = _entry(config.arch).net
    if net is None:
        raise ConfigError(
            f"{config.arch!r} is not a learned net; learned: {list(learned_reconstructors())}"
        )
    return net(config=config)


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
    entry = _entry(config.arch)
    if entry.reconstructor is not None:
        return entry.reconstructor(config)
    if weights is None:
        return NetReconstructor(config.arch, build_net(config), device=device, precision=precision)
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
    """Build the reconstructor ``name`` (registered: "e2vid", "firenet", "filter", ...).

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
        ConfigError: an unknown name (the message lists the known ones), an unknown config
            field or a bad value.
        WeightsError: no shipped weights (the message says how to train them), weights that
            do not load, or overrides that contradict the weights.

    Examples:
        >>> rec = build("firenet", pretrained=False)
        >>> rec.net.num_parameters()
        37777
        >>> build("filter").config.contrast
        0.2
    """
    entry = _entry(name)
    if entry.reconstructor is not None:
        return entry.reconstructor(make_config(name, **overrides))
    if weights is None and not pretrained:
        return from_config(make_config(name, **overrides), device=device, precision=precision)
    path = Path(weights) if weights is not None else recon_weights.shipped_weights_path(name)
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
