"""The registry of stereo nets: :func:`build` from a config, :func:`build_from_name` from a preset.

A new net is one file (a :class:`StereoNet` subclass built from a :class:`StereoConfig`) plus one
``register("<name>", presets={...}, options=NetOptions)(Net)`` call in
``evstereo/stereo/__init__.py``. Its own options (a frozen dataclass, ``options=``) live in the
config's ``options`` mapping, checked when the net is built and read with
:meth:`StereoConfig.net_options`; no edit of :class:`StereoConfig` is needed.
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
NET_OPTIONS: dict[str, type] = {}
"""Registry name -> the options dataclass of a net registered with ``options=``."""


def register(
    name: str,
    *,
    presets: Mapping[str, StereoConfig] | None = None,
    options: type | None = None,
) -> Callable[[type[StereoNet]], type[StereoNet]]:
    """Class decorator adding a :class:`StereoNet` subclass under ``name``, with its preset
    configs by size (``{"cpu": StereoConfig(name=name, ...)}``) for :func:`config_from_name`
    and the dataclass of its own options (``StereoConfig.options``), if it has any.

    Raises:
        ConfigError: the name is taken, or a preset names another net.
    """
    for size, config in (presets or {}).items():
        if config.name != name:
            raise ConfigError(f"the '{size}' preset of '{name}' is a config of '{config.name}'")

    def add(cls: type[StereoNet]) -> type[StereoNet]:
        NETS.register(name, cls)
        if options is not None:
            NET_OPTIONS[name] = options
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
        ConfigError: (a ``ValueError``) ``config.name`` is not registered (the message lists
            the known names), or ``config.options`` does not fit the net's options.
    """
    if not isinstance(config, StereoConfig):
        raise TypeError(f"build expects a StereoConfig, got {type(config).__name__}")
    net = NETS.get(config.name)
    if config.name in NET_OPTIONS:
        config.net_options(NET_OPTIONS[config.name])  # unknown keys, wrong types: errors now
    elif config.options:
        raise ConfigError(
            f"the stereo net '{config.name}' takes no options, got {sorted(config.options)}"
        )
    return net(config)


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
