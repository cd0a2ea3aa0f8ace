"""The registry of stereo nets: :func:`build` from a config, :func:`build_from_name` from a preset.

A new net is one file (a :class:`StereoNet` subclass built from a :class:`StereoConfig`) plus one
``register("<name>", presets={...})(Net)`` call in ``evstereo/stereo/__init__.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from evstereo.config import from_dict, to_dict
from evstereo.errors import ConfigError
from evstereo.registry import Registry
from evstereo.stereo.base import StereoNet
from evstereo.stereo.config import PRESETS, StereoConfig, preset

NETS: Registry[Callable[[StereoConfig], StereoNet]] = Registry("stereo net")
"""Registry name -> :class:`StereoNet` subclass (called with its config)."""


def register(
    name: str, *, presets: Mapping[str, StereoConfig] | None = None
) -> Callable[[type[StereoNet]], type[StereoNet]]:
    """Class decorator adding a :class:`StereoNet` subclass under ``name``, with its preset
    configs by size (``{"cpu": StereoConfig(name=name, ...)}``) for :func:`config_from_name`.

    Raises:
        ConfigError: the name is taken, or a preset names another net.
    """
    for size, config in (presets or {}).items():
        if config.name != name:
            raise ConfigError(f"the '{size}' preset of '{name}' is a config of '{config.name}'")

    def add(cls: type[StereoNet]) -> type[StereoNet]:
        NETS.register(name, cls)
        for size, config in (presets or {}).items():
            PRESETS[(name, size)] = config
        return cls

    return add


def known_nets() -> list[str]:
    """Registered net names, sorted."""
    return NETS.names()


def build(config: StereoConfig) -> StereoNet:
    """The net that ``config`` describes, freshly initialised.

    Raises:
        ConfigError: (a ``ValueError``) ``config.name`` is not registered; the message lists
            the known names.
    """
    if not isinstance(config, StereoConfig):
        raise TypeError(f"build expects a StereoConfig, got {type(config).__name__}")
    return NETS.get(config.name)(config)


def config_from_name(name: str, size: str = "cpu", **overrides: Any) -> StereoConfig:
    """The preset config of ``name`` at ``size`` with field overrides.

    Overrides are field names of :class:`StereoConfig`; nested sections take mappings that
    are merged into the preset (``aanet={"num_fusions": 2}``) or dataclass instances.

    Raises:
        ConfigError: unknown name, size or field, or a value of the wrong type.
    """
    NETS.get(name)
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
