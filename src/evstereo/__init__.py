"""evstereo: intensity-event stereo matching trained without ground-truth disparity.

Conventions (``docs/conventions.md``): left = intensity camera, right = event camera;
disparity is non-negative pixels with ``x_r = x_l - d``; events are a structure of arrays
(:class:`evstereo.events.Events`); images are float32 in [0, 1].
"""

from evstereo.errors import (
    CalibrationError,
    ConfigError,
    EmptyWindowError,
    EventsError,
    EvStereoError,
    FormatError,
    MissingDependencyError,
    ShapeError,
    TrainingError,
    UnknownFormatError,
    WeightsError,
)

__version__ = "0.1.0"

__all__ = [
    "CalibrationError",
    "ConfigError",
    "EmptyWindowError",
    "EvStereoError",
    "EventsError",
    "FormatError",
    "MissingDependencyError",
    "ShapeError",
    "StereoPipeline",
    "TrainingError",
    "UnknownFormatError",
    "WeightsError",
    "__version__",
]


def __getattr__(name: str) -> object:
    """Lazy attributes: ``evstereo.StereoPipeline`` imports torch only when first used."""
    if name == "StereoPipeline":
        from evstereo.pipeline import StereoPipeline

        return StereoPipeline
    raise AttributeError(f"module 'evstereo' has no attribute {name!r}")
