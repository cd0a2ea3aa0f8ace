"""The project's exception types.

Every user mistake raises a subclass of :class:`EvStereoError`, so callers (and the CLI) can
catch one base type. Each subclass also derives from the built-in type it refines, so code that
already catches ``ValueError`` or ``OSError`` keeps working.
"""

from __future__ import annotations


class EvStereoError(Exception):
    """Base class of every error that evstereo raises on purpose."""


class EventsError(EvStereoError, ValueError):
    """Event arrays that break the layout: time order, coordinates, polarity, lengths."""


class EmptyWindowError(EventsError):
    """A time window, slice or representation that holds no events."""


class FormatError(EvStereoError, OSError):
    """A file that is not in the format it claims, is truncated, or is laid out wrongly."""


class UnknownFormatError(FormatError):
    """A file whose format can be neither guessed from its content nor from its extension."""


class OutputPathError(EvStereoError, OSError):
    """An output path that cannot be written: a folder, a path under a regular file, a folder
    without write permission."""


class MissingDependencyError(EvStereoError, ImportError):
    """An optional dependency that a feature needs is not installed."""

    def __init__(self, package: str, extra: str, feature: str) -> None:
        super().__init__(
            f"{feature} needs the optional package '{package}': install it with "
            f"`pip install 'evstereo[{extra}]'` (or `uv sync --extra {extra}`)."
        )
        self.package = package
        self.extra = extra


class ConfigError(EvStereoError, ValueError):
    """A configuration file or override with unknown keys, wrong types or bad values."""


class DeviceError(ConfigError):
    """A compute device that is not there (``cuda`` without a GPU, ``cuda:3`` on one GPU) or
    whose name torch does not know."""


class CalibrationError(EvStereoError, ValueError):
    """A calibration file with missing or inconsistent fields."""


class ShapeError(EvStereoError, ValueError):
    """An array or tensor whose shape or dtype is not what a function documents."""


class TrainingError(EvStereoError, RuntimeError):
    """A training run that cannot go on (non-finite loss, incompatible checkpoint)."""


class WeightsError(EvStereoError, OSError):
    """Trained weights that are missing, unreadable, or do not match their model card."""


class EvStereoWarning(UserWarning):
    """Base class of the warnings evstereo gives: the input was read, but not all of it."""


class TruncatedFileWarning(EvStereoWarning):
    """A file that ends inside a record: what is whole was read, the rest left undecoded.

    Attributes:
        path: the file.
        undecoded_bytes: how many bytes at its end were not decoded.
    """

    def __init__(self, message: str, *, path: str = "", undecoded_bytes: int = 0) -> None:
        super().__init__(message)
        self.path = path
        self.undecoded_bytes = undecoded_bytes
