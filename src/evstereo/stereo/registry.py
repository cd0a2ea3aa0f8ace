"""The registry of stereo nets: :func:`build` from a config, :func:`build_from_name` from a preset."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from evstereo.config import from_dict, to_dict
from evstereo.errors import ConfigError
from evstereo.stereo.base import StereoNet
from evstereo.stereo.config import StereoConfig, preset

_REGISTRY: dict[str, Callable[[StereoConfig], StereoNet]] = {}


def register(name: str) -> Callable[[type[StereoNet]], type[StereoNet]]:
    """Class decorator adding a :class:`StereoNet` subclass under ``name``."""

    def add(cls: type[StereoNet]) -> type[StereoNet]:
        if name in _REGISTRY:
            raise ValueError(f"stereo net '{name}' is already registered")
        _REGISTRY[name] = cls
        return cls

    return add


def known_nets() -> list[str]:
    """Registered net names, sorted."""
    return sorted(_REGISTRY)


def build(config: StereoConfig) -> StereoNet:
    """The net that ``config`` describes, freshly initialised.

    Raises:
        ConfigError: (a ``ValueError``) ``config.name`` is not registered; the message lists
            the known names.
    """
    if not isinstance(config, StereoConfig):
        raise TypeError(f"build expects a StereoConfig, got {type(config).__name__}")
    if config.name not in _REGISTRY:
        raise ConfigError(f"unknown stereo net '{config.name}'; known nets are {known_nets()}")
    return _REGISTRY[config.name](config)


def config_from_name(name: str, size: str = "cpu", **overrides: Any) -> StereoConfig:
    """The preset config of ``name`` at ``size`` with field overrides.

    Overrides are field names of :class:`StereoConfig`; nested sections take mappings that
    are merged into the preset (``aanet={"num_fusions": 2}``) or dataclass instances.

    Raises:
        ConfigError: unknown name, size or field, or a value of the wrong type.
    """
    if name not in _REGISTRY:
        raise ConfigError(f"unknown stereo net '{name}'; known nets are {known_nets()}")
    data = to_dict(preset(name, size))
    for key, value in overrides.items():
        value = to_dict(value)
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    return from_dict(StereoConfig, data, where=f"{name}-{size}")


def build_from_name(name: str, size: str = "cpu", **overrides: Any) -> StereoNet:
    """Build the preset ``name`` (``"aanet"`` | ``"deeppruner"``) at ``size`` (``"cpu"`` |
    ``"paper"``), with overrides as in :func:`config_from_name`."""
    return build(config_from_name(name, size, **overrides))
