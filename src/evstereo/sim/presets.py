"""Settings of the event simulator: the :class:`SimulatorConfig` dataclass and named presets.

The presets follow the figures that v2e documents (its defaults and its ``clean``/``noisy`` presets):

============  ==========  =====  =========  ========  ========  ==========
preset        C on / off  sigma  low-pass   leak      shot      refractory
============  ==========  =====  =========  ========  ========  ==========
clean         0.2 / 0.2   0.02   off        off       off       none
noisy         0.2 / 0.2   0.05   30 Hz      0.1 Hz    5 Hz      500 us
v2e_default   0.2 / 0.2   0.03   300 Hz     0.01 Hz   0.001 Hz  500 us
============  ==========  =====  =========  ========  ========  ==========
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from evstereo.errors import ConfigError

DEFAULT_LOG_KNEE = 20.0 / 255.0
"""Intensity (on the 0..1 scale) below which the log response is linear, as in v2e."""


@dataclass(frozen=True)
class SimulatorConfig:
    """Parameters of :class:`evstereo.sim.EventSimulator` (thresholds in log-intensity units).

    Attributes:
        threshold_on: nominal ON contrast threshold C_on (change of log intensity per event).
        threshold_off: nominal OFF contrast threshold C_off (positive number).
        threshold_sigma: standard deviation of the per-pixel Gaussian mismatch of both
            thresholds (drawn once from the seed); 0 gives identical pixels.
        min_threshold: thresholds drawn below this are clipped up to it (keeps them positive).
        refractory_us: after an event, a pixel drops its events for this many microseconds
            (its reference level still follows the signal); 0 disables the check.
        leak_rate_hz: rate of leak (ON) events of a static pixel; the reference drifts down by
            ``leak_rate_hz * C_on`` per second, as in v2e; 0 disables leak.
        leak_jitter_fraction: relative standard deviation of the per-pixel leak rate.
        shot_noise_rate_hz: Poisson rate of shot-noise events per pixel, random polarity;
            0 disables shot noise.
        cutoff_hz: cutoff of the first-order low-pass filter on log intensity
            (tau = 1 / (2 pi f)); the filter's rate is scaled by ``(255 I + 20) / 275`` so
            dark pixels respond slower, as in v2e; 0 disables the filter.
        log_knee: intensity (0..1 scale) below which the log response is a straight line
            through zero, ``L = I * ln(255 k) / k``; above it ``L = ln(255 I)``. The default
            20/255 is v2e's ``lin_log``. Must be above 1/255.
    """

    threshold_on: float = 0.2
    threshold_off: float = 0.2
    threshold_sigma: float = 0.03
    min_threshold: float = 0.01
    refractory_us: int = 0
    leak_rate_hz: float = 0.0
    leak_jitter_fraction: float = 0.1
    shot_noise_rate_hz: float = 0.0
    cutoff_hz: float = 0.0
    log_knee: float = DEFAULT_LOG_KNEE

    def __post_init__(self) -> None:
        for name in ("threshold_on", "threshold_off", "min_threshold"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"SimulatorConfig.{name} must be a positive number, got {value}")
        for name in (
            "threshold_sigma",
            "leak_rate_hz",
            "leak_jitter_fraction",
            "shot_noise_rate_hz",
            "cutoff_hz",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"SimulatorConfig.{name} must be a number >= 0, got {value}")
        if int(self.refractory_us) != self.refractory_us or self.refractory_us < 0:
            raise ConfigError(
                f"SimulatorConfig.refractory_us must be an integer >= 0, got {self.refractory_us}"
            )
        if not (1.0 / 255.0 < self.log_knee <= 1.0):
            raise ConfigError(
                f"SimulatorConfig.log_knee must lie in (1/255, 1], got {self.log_knee}"
            )


PRESETS: dict[str, SimulatorConfig] = {
    "clean": SimulatorConfig(threshold_sigma=0.02),
    "noisy": SimulatorConfig(
        threshold_sigma=0.05,
        cutoff_hz=30.0,
        leak_rate_hz=0.1,
        shot_noise_rate_hz=5.0,
        refractory_us=500,
    ),
    "v2e_default": SimulatorConfig(
        threshold_sigma=0.03,
        cutoff_hz=300.0,
        leak_rate_hz=0.01,
        shot_noise_rate_hz=0.001,
        refractory_us=500,
    ),
}
"""The named settings of :meth:`EventSimulator.from_preset`."""


def preset_config(name: str, **overrides: object) -> SimulatorConfig:
    """The :class:`SimulatorConfig` of preset ``name``, with fields replaced by ``overrides``.

    Raises:
        ConfigError: ``name`` is not a known preset or an override is not a field.

    Examples:
        >>> preset_config("noisy").cutoff_hz
        30.0
        >>> preset_config("clean", threshold_sigma=0.0).threshold_sigma
        0.0
    """
    if name not in PRESETS:
        raise ConfigError(f"unknown simulator preset {name!r}; known presets: {sorted(PRESETS)}")
    try:
        return replace(PRESETS[name], **overrides)  # type: ignore[arg-type]
    except TypeError as exc:
        raise ConfigError(f"bad override for preset {name!r}: {exc}") from None
