"""EDI with the event sensor's own response curve: a log response with a linear segment below a
knee (v2e's ``lin_log``, the response of :class:`evstereo.sim.EventSimulator`).

An event sensor fires when its response ``R(I)`` has moved by the contrast threshold ``c``
since the pixel's last event. Plain EDI (:func:`evstereo.apps.deblur`) takes ``R = log``: each
event multiplies the intensity by ``e^{±c}``. Real photoreceptors and the simulator respond
linearly in the dark (dark current and the simulator's knee): below the knee ``k``

    R(I) = I · ln(255 k) / k   (I < k),        R(I) = ln(255 I)   (I >= k),

so an event there is an *additive* step ``c k / ln(255 k)`` of intensity, smaller in log units
than ``c`` (at ``I = k/2`` about a third of it). The EDI model becomes

    I(t) = R⁻¹(R(I(f)) + c E(t)),        g B = (1/T) ∫ I(t) dt,

with ``I`` the event sensor's intensity, ``B`` the left camera's linear luminance and ``g``
the ratio of the two cameras' gains (:attr:`LinLogResponse.gain`, a calibration quantity like
``c``). The mean is increasing in ``I(f)``, so each pixel's ``I(f)`` is found by bisection
(:func:`latent_intensity`), one weighted ``np.bincount`` per step.

Glossary: ``H``, ``W`` rows and columns, ``E`` events, ``N`` frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from evstereo.apps.edi import ExposureEvents

DEFAULT_KNEE = 20.0 / 255.0
"""The simulator's and v2e's knee: intensity (0..1) below which the response is linear."""


@dataclass(frozen=True)
class LinLogResponse:
    """A log response with a linear segment below ``knee`` (module docstring).

    Args:
        knee: the event sensor's intensity (0..1 scale) below which it responds linearly,
            in ``(1/255, 1]``.
        gain: the event sensor's intensity per unit of the left camera's linear luminance
            (the two cameras' gain ratio; 1 when they are exposed alike), ``> 0``.

    Examples:
        >>> r = LinLogResponse()
        >>> [round(float(v), 4) for v in r.forward(np.array([0.0, 20 / 255, 1.0]))]
        [0.0, 2.9957, 5.5413]
        >>> round(float(r.inverse(r.forward(np.array(0.03)))), 12)
        0.03
    """

    knee: float = DEFAULT_KNEE
    gain: float = 1.0

    def __post_init__(self) -> None:
        if not (1.0 / 255.0 < self.knee <= 1.0):
            raise ValueError(f"knee must lie in (1/255, 1], got {self.knee}")
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise ValueError(f"gain must be a positive number, got {self.gain}")

    @property
    def slope(self) -> float:
        """``dR/dI`` of the linear segment, ``ln(255 k) / k``."""
        return math.log(255.0 * self.knee) / self.knee

    def forward(self, intensity: np.ndarray) -> np.ndarray:
        """``R(I)`` of intensities in ``[0, 1]`` (any shape), float64."""
        x = np.asarray(intensity, dtype=np.float64)
        return np.where(x >= self.knee, np.log(np.maximum(x, self.knee) * 255.0), x * self.slope)

    def inverse(self, response: np.ndarray) -> np.ndarray:
        """``R⁻¹(r)``, float64; responses below 0 give 0 (no negative light)."""
        r = np.asarray(response, dtype=np.float64)
        at_knee = math.log(255.0 * self.knee)
        return np.where(
            r >= at_knee, np.exp(np.minimum(r, 50.0)) / 255.0, np.maximum(r, 0.0) / self.slope
        )


def _mean_over_exposure(
    exposure: ExposureEvents, response: LinLogResponse, latent: np.ndarray, c: float
) -> np.ndarray:
    """``(1/T) ∫ R⁻¹(R(latent) + c E(t)) dt`` per pixel, ``(H W,)``; ``latent`` ``(H W,)``."""
    r = response.forward(latent)
    ref = exposure.ref_level
    inside = exposure.duration_us * response.inverse(
        r[exposure.pixel] + c * (exposure.level - ref[exposure.pixel])
    )
    before = exposure.lead_us * response.inverse(r - c * ref)  # before a pixel's first event
    total = np.bincount(exposure.pixel, weights=inside, minlength=latent.size) + before
    return total / float(exposure.t_end_us - exposure.t_start_us)


def latent_intensity(
    exposure: ExposureEvents,
    blurred_luminance: np.ndarray,
    c: float,
    response: LinLogResponse,
    *,
    iterations: int = 40,
) -> np.ndarray:
    """The sharp linear luminance at ``f`` under the lin-log response (module docstring).

    Args:
        exposure: :func:`evstereo.apps.edi.prepare_exposure` of the aligned events.
        blurred_luminance: ``(H, W)`` the left camera's linear blurred luminance, ``>= 0``.
        c: contrast threshold, response units per event (``> 0``).
        response: the sensor's curve and the cameras' gain ratio.
        iterations: bisection steps (each halves the bracket).

    Returns:
        ``(H, W)`` float64 latent luminance at ``f``, the left camera's linear units.
    """
    H, W = exposure.height, exposure.width
    target = response.gain * np.asarray(blurred_luminance, dtype=np.float64).reshape(-1)
    low = np.zeros(H * W)
    high = np.ones(H * W)
    for _ in range(60):  # widen until the bracket holds the answer (the mean grows with I(f))
        short = _mean_over_exposure(exposure, response, high, c) < target
        if not short.any():
            break
        high = np.where(short, 4.0 * high, high)
    for _ in range(int(iterations)):
        mid = 0.5 * (low + high)
        below = _mean_over_exposure(exposure, response, mid, c) < target
        low, high = np.where(below, mid, low), np.where(below, high, mid)
    return (0.5 * (low + high) / response.gain).reshape(H, W)


def frames_from_latent(
    latent: np.ndarray, sums: np.ndarray, c: float, response: LinLogResponse
) -> np.ndarray:
    """``(N, H, W)`` linear luminance at the frame times, ``R⁻¹(R(g L(f)) + c E(t)) / g``.

    Args:
        latent: ``(H, W)`` :func:`latent_intensity`.
        sums: ``(N, H, W)`` event sums from ``f`` (:func:`evstereo.apps.event_sums`).
    """
    g = response.gain
    return response.inverse(response.forward(g * latent)[None] + c * sums) / g
