"""Multi-modal stereo nets: AANet-style and DeepPruner-style, one feature branch per modality.

Build one with :func:`build` (a :class:`StereoConfig`) or :func:`build_from_name`; every net is a
:class:`StereoNet` whose ``forward`` returns a :class:`StereoOutput`.
"""

from evstereo.stereo.aanet import AANet
from evstereo.stereo.base import StereoNet, StereoOutput, mirror, to_modality_specific
from evstereo.stereo.config import (
    AANetOptions,
    DeepPrunerOptions,
    Modality,
    StereoConfig,
    preset,
)
from evstereo.stereo.cost import correlation_volume, soft_argmin
from evstereo.stereo.deeppruner import DeepPruner
from evstereo.stereo.registry import build, build_from_name, config_from_name, known_nets, register

register("aanet")(AANet)
register("deeppruner")(DeepPruner)

__all__ = [
    "AANet",
    "AANetOptions",
    "DeepPruner",
    "DeepPrunerOptions",
    "Modality",
    "StereoConfig",
    "StereoNet",
    "StereoOutput",
    "build",
    "build_from_name",
    "config_from_name",
    "correlation_volume",
    "known_nets",
    "mirror",
    "preset",
    "register",
    "soft_argmin",
    "to_modality_specific",
]
