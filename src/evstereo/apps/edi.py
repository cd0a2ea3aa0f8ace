"""Event-based double integral (EDI) deblurring, after Pan et al., "Bringing a Blurry Frame
Alive at High Frame-Rate with an Event Camera" (CVPR 2019).

Model. A blurred frame is the mean of the latent (sharp) frames over its exposure
``[t_s, t_e]`` of length ``T``, and between events a pixel's log intensity is constant while
each event moves it by ``c`` times its polarity:

    B = (1/T) ∫ L(t) dt,        L(t) = L(f) · exp(c · E(t)),

with ``E(t)`` the signed sum of the pixel's events from the reference time ``f`` to ``t``
(negative of the sum from ``t`` to ``f`` when ``t < f``). So

    L(f) = B / ((1/T) ∫ exp(c · E(t)) dt),         L(t) = L(f) · exp(c · E(t)).

The events must be on the intensity camera's grid: align them first
(:func:`evstereo.apps.align_events`).

Photometry. The model holds for *linear* intensity (the event camera responds to log linear
luminance). The left camera is an RGB camera with its own gain and response, so the blurred
image is linearised first, ``B_lin = B^gamma`` (``gamma`` a documented parameter, 2.2 for an
sRGB-like response, 1 for a linear camera; the gains of the two cameras cancel in the ratio).
The denominator is one number per pixel, shared by the three channels, so deblurring each
linear channel and re-colouring the linear luminance by the ratio ``L(f) / B`` are the same
operation; this module divides each linear channel. The result is re-encoded with
``x^(1/gamma)`` and clipped to ``[0, 1]``.

Integration. ``integration="exact"`` (the default) integrates exactly: ``E`` is piecewise
constant between a pixel's events, so ``∫ exp(c E) dt`` is a sum over the pixel's events of
(time to its next event, or to ``t_e``) times ``exp(c`` · the level after it``)``, plus the time
before its first event. The events are sorted by pixel once (a stable argsort keeps time order
inside each pixel), the levels are per-pixel cumulative sums, and one weighted
``np.bincount`` per value of ``c`` gives every pixel's integral (:class:`ExposureEvents`).
``integration="discrete"`` evaluates ``E`` at the centres of ``num_steps`` equal sub-intervals
(the published code's discretisation), and converges to the exact value as ``1/num_steps``.

Contrast. ``c`` (log-intensity change per event, the sensor's contrast threshold) is given, or
searched per frame by minimising a sharpness energy of ``L(f)`` over ``[c_min, c_max]``
(:func:`estimate_contrast`): a coarse grid, then golden-section search inside the bracket of the
best grid point. The energies (``energy=``):

* ``"tv"``: total variation ``mean(|∂x L| + |∂y L|)`` of the gray latent image. A monotone
  edge has the same TV whether sharp or blurred; a wrong ``c`` leaves residual ghosts of the
  edge (over- or under-correction), which add variation. This is EDI's first term.
* ``"edge"``: minus the normalised cross-correlation between the gradient magnitude of
  ``L(f)`` and the event-count image of the events near ``f`` (within ``T/8``): a sharp
  latent image has its edges where the events of time ``f`` are. EDI's second term.
* ``"tv+edge"`` (the default): ``TV(L) / TV(B) - edge_weight · NCC`` (EDI's combination).

Why the default, and its limits. On an ideal case (log intensity exactly ``c`` times an
integer level, so the true ``c`` recovers the sharp frame exactly) TV alone grows with ``c``
everywhere — thin features lose variation when blurred, so TV prefers the blurred image and the
search stops at ``c_min`` — but its slope jumps at the true ``c``, where over-correction starts;
the NCC grows smoothly and ``"edge"`` alone over-corrects. ``TV/TV(B) - 2 NCC`` lands near that
kink, below it on some textures (``tests/apps/test_app_edi.py``). The search is a heuristic:
where the sensor's threshold is known (calibrated with :mod:`evstereo.rig.threshold`), pass
``c``. On simulated sequences with threshold noise the searched ``c`` is smaller than the
sensor's threshold, and PSNR-wise better: the per-pixel residue (up to ``c`` in log units) makes
a smaller correction the safer one (``docs/applications.md``).

Weights and response. Events pulled between two right pixels carry a weight each
(:func:`evstereo.apps.gather_events_to_left_subpixel`); ``weights=`` counts each polarity by
it. ``response=`` (:class:`evstereo.apps.edi_response.LinLogResponse`) replaces the pure log
model by the sensor's lin-log curve (:mod:`evstereo.apps.edi_response`).

Glossary: ``N`` frames, ``H``, ``W`` rows and columns, ``E`` events, ``K`` sub-intervals.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from evstereo.apps.edi_response import LinLogResponse, frames_from_latent, latent_intensity
from evstereo.errors import EventsError, ShapeError
from evstereo.events import Events

DEFAULT_GAMMA = 2.2
"""The left camera's response exponent assumed by default: ``value = linear^(1/gamma)``."""

DEFAULT_C_RANGE = (0.05, 0.8)
"""The contrast search bracket ``(c_min, c_max)``, log units per event."""

ENERGIES = ("tv", "edge", "tv+edge")
INTEGRATIONS = ("exact", "discrete")
GRAY_WEIGHTS = np.array([0.299, 0.587, 0.114])
GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


# --- photometry ------------------------------------------------------------------------------


def linearize(image: np.ndarray, gamma: float = DEFAULT_GAMMA) -> np.ndarray:
    """Linear intensity of a camera image: ``clip(image, 0, 1)^gamma``, float64, same shape."""
    if gamma <= 0:
        raise ValueError(f"gamma must be > 0, got {gamma}")
    return np.power(np.clip(np.asarray(image, dtype=np.float64), 0.0, 1.0), gamma)


def encode(linear: np.ndarray, gamma: float = DEFAULT_GAMMA) -> np.ndarray:
    """The camera image of linear intensity: ``clip(linear, 0, 1)^(1/gamma)``, float32."""
    return np.power(np.clip(linear, 0.0, 1.0), 1.0 / gamma).astype(np.float32)


def to_gray(image: np.ndarray) -> np.ndarray:
    """``(H, W)`` gray of an ``(H, W)`` or ``(H, W, 3)`` image (Rec. 601 weights), float64."""
    image = np.asarray(image, dtype=np.float64)
    return image @ GRAY_WEIGHTS if image.ndim == 3 else image


def check_image(image: np.ndarray, sensor_size: tuple[int, int], name: str) -> np.ndarray:
    """``image`` as float64 ``(H, W)`` or ``(H, W, 3)`` of the events' sensor size."""
    image = np.asarray(image)
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
        raise ShapeError(f"{name} must be (H, W) or (H, W, 3), got shape {image.shape}")
    if image.shape[:2] != tuple(sensor_size):
        raise ShapeError(
            f"{name} is {image.shape[0]}x{image.shape[1]} but the events are on a "
            f"{sensor_size[0]}x{sensor_size[1]} sensor: align and crop them to the image grid"
        )
    if image.dtype.kind not in "fiu":
        raise ShapeError(f"{name} must be a real image, got dtype {image.dtype}")
    if image.dtype.kind in "iu":
        image = image / float(np.iinfo(image.dtype).max)
    return np.asarray(image, dtype=np.float64)


# --- event sums ------------------------------------------------------------------------------


def _flat_pixel(events: Events) -> np.ndarray:
    return events.y.astype(np.int64) * events.width + events.x.astype(np.int64)


def event_sums(
    events: Events, t_from_us: int, times_us: np.ndarray, weights: np.ndarray | None = None
) -> np.ndarray:
    """``E(t_from -> t)`` per pixel for each time: the signed sum of the events with
    ``t_from < t_e <= t`` (minus the sum over ``t < t_e <= t_from`` when ``t < t_from``), so
    that ``L(t)`` includes the events at ``t`` itself (right-continuous).

    Args:
        events: ``E`` events, sensor ``H`` x ``W``.
        t_from_us: the reference time, microseconds.
        times_us: ``(N,)`` query times, microseconds, any order.
        weights: ``(E,)`` float weight of each event's polarity (sub-pixel alignment,
            :func:`evstereo.apps.gather_events_to_left_subpixel`); None: 1.

    Returns:
        ``(N, H, W)`` float64.

    Examples:
        >>> ev = Events(x=[0, 0], y=[0, 0], t=[10, 20], p=[1, 1], height=1, width=1)
        >>> event_sums(ev, 15, np.array([0, 15, 25]))[:, 0, 0].tolist()
        [-1.0, 0.0, 1.0]
        >>> event_sums(ev, 10, np.array([10, 20]))[:, 0, 0].tolist()
        [0.0, 1.0]
    """
    times = np.asarray(times_us, dtype=np.int64).reshape(-1)
    H, W = events.sensor_size
    queries = np.concatenate([[int(t_from_us)], times])
    order = np.argsort(queries, kind="stable")
    sorted_q = queries[order]
    # an event counts into C(q) = sum_{t_e <= q} p for every query q at or after it
    first = np.searchsorted(sorted_q, events.t, side="left")  # (E,) first query index counting
    K = len(sorted_q)
    signed = events.p if weights is None else events.p * _check_weights(weights, len(events))
    hist = np.bincount(
        _flat_pixel(events) * (K + 1) + first, weights=signed, minlength=H * W * (K + 1)
    ).reshape(H * W, K + 1)
    cum = np.cumsum(hist, axis=1)[:, :K]  # (H W, K): C at each sorted query
    at = np.empty_like(cum)
    at[:, order] = cum
    return (at[:, 1:] - at[:, :1]).T.reshape(len(times), H, W)


def _check_weights(weights: np.ndarray, count: int) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (count,):
        raise ShapeError(f"weights must be (E,) = ({count},), one per event, got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite")
    return w


def _window_weights(
    events: Events, weights: np.ndarray | None, t_start_us: int, t_end_us: int
) -> np.ndarray | None:
    """The weights of ``events.window(t_start, t_end)``'s events (None stays None)."""
    if weights is None:
        return None
    w = _check_weights(weights, len(events))
    i, j = events.index_range(int(t_start_us), int(t_end_us))
    return w[i:j]


@dataclass(frozen=True, eq=False)
class ExposureEvents:
    """The events of one exposure laid out for exact integration (:func:`prepare_exposure`).

    Attributes:
        height, width: the sensor.
        t_start_us, t_end_us, t_ref_us: exposure and reference time ``f``, microseconds.
        pixel: ``(E,)`` int64 flat pixel of each event, events sorted by pixel then time.
        level: ``(E,)`` float64 the pixel's ``E(t)`` from ``t_start`` just after the event.
        duration_us: ``(E,)`` float64 from the event to the pixel's next event (or ``t_end``).
        lead_us: ``(H W,)`` float64 from ``t_start`` to the pixel's first event (``T`` if none).
        ref_level: ``(H W,)`` float64 the pixel's ``E`` from ``t_start`` to ``f`` (events at
            ``f`` included).
    """

    height: int
    width: int
    t_start_us: int
    t_end_us: int
    t_ref_us: int
    pixel: np.ndarray
    level: np.ndarray
    duration_us: np.ndarray
    lead_us: np.ndarray
    ref_level: np.ndarray

    def mean_exp(self, c: float) -> np.ndarray:
        """``(1/T) ∫ exp(c E(t)) dt`` over the exposure, ``E`` from ``f``: ``(H, W)`` float64."""
        T = float(self.t_end_us - self.t_start_us)
        integral = self.lead_us + np.bincount(
            self.pixel,
            weights=self.duration_us * np.exp(c * self.level),
            minlength=self.height * self.width,
        )
        return (integral * np.exp(-c * self.ref_level) / T).reshape(self.height, self.width)


def prepare_exposure(
    events: Events,
    t_start_us: int,
    t_end_us: int,
    t_ref_us: int | None = None,
    weights: np.ndarray | None = None,
) -> ExposureEvents:
    """Sort the events of ``[t_start, t_end)`` by pixel for exact integration.

    Args:
        events: events on the image grid (any span; the exposure's are taken).
        t_start_us, t_end_us: the exposure, microseconds, ``t_start < t_end``.
        t_ref_us: the reference time ``f`` inside the exposure; default the middle.
        weights: ``(E,)`` float weight of each of ``events``' polarities (sub-pixel
            alignment); None: 1.

    Raises:
        EventsError: an empty or reversed exposure, or ``f`` outside it.
    """
    t_s, t_e, f = _check_times(t_start_us, t_end_us, t_ref_us)
    w = _window_weights(events, weights, t_s, t_e)
    ev = events.window(t_s, t_e)
    H, W = ev.sensor_size
    signed = ev.p.astype(np.float64) if w is None else ev.p * w  # (E,)
    pixel = _flat_pixel(ev)
    order = np.argsort(pixel, kind="stable")  # by pixel, time order kept inside each pixel
    pixel, t, p = pixel[order], ev.t[order].astype(np.float64), signed[order]
    new = np.r_[True, pixel[1:] != pixel[:-1]] if len(pixel) else np.zeros(0, bool)
    cum = np.cumsum(p)
    start_index = np.maximum.accumulate(np.where(new, np.arange(len(p)), 0))  # group start
    level = cum - (cum[start_index] - p[start_index])  # cumulative sum inside the pixel
    last = np.r_[new[1:], True] if len(pixel) else np.zeros(0, bool)
    next_t = np.where(last, float(t_e), np.r_[t[1:], float(t_e)])
    lead = np.full(H * W, float(t_e - t_s))
    lead[pixel[new]] = t[new] - t_s
    before = ev.t <= f
    ref_level = np.bincount(_flat_pixel(ev)[before], weights=signed[before], minlength=H * W)
    return ExposureEvents(
        H, W, t_s, t_e, f, pixel, level, next_t - t, lead, ref_level.astype(np.float64)
    )


def _check_times(t_start_us: int, t_end_us: int, t_ref_us: int | None) -> tuple[int, int, int]:
    t_s, t_e = int(t_start_us), int(t_end_us)
    if t_e <= t_s:
        raise EventsError(f"the exposure must end after it starts, got [{t_s}, {t_e}] us")
    f = (t_s + t_e) // 2 if t_ref_us is None else int(t_ref_us)
    if not t_s <= f <= t_e:
        raise EventsError(f"the reference time {f} us lies outside the exposure [{t_s}, {t_e}] us")
    return t_s, t_e, f


def check_coverage(span_us: tuple[int, int], t_start_us: int, t_end_us: int) -> None:
    """Raise :class:`EventsError` unless the recording ``span_us = [lo, hi)`` covers the
    exposure ``[t_start, t_end)`` (both half open: ``lo <= t_start`` and ``t_end <= hi``).

    A recording's span is the window it was read or aligned over (``evstereo align`` writes it
    beside its output); without one, :func:`events_span` of the events."""
    lo, hi = int(span_us[0]), int(span_us[1])
    if t_start_us < lo or t_end_us > hi:
        raise EventsError(
            f"the events must cover the exposure [{t_start_us}, {t_end_us}) us, but they span "
            f"only [{lo}, {hi}) us: use events recorded over the whole exposure (check the "
            "frame times and the clock offset)"
        )


def events_span(events: Events) -> tuple[int, int]:
    """The half-open span ``[first event, last event + 1)`` of events, microseconds.

    Raises:
        EventsError: no events (pass the recording's span instead).
    """
    if len(events) == 0:
        raise EventsError(
            "no events, so their time span is unknown: pass span_us (the window they were "
            "recorded over) if the scene is static"
        )
    return int(events.t[0]), int(events.t[-1]) + 1


def exposure_mean_exp(
    events: Events,
    t_start_us: int,
    t_end_us: int,
    c: float,
    *,
    t_ref_us: int | None = None,
    integration: str = "exact",
    num_steps: int = 64,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """The EDI denominator ``(1/T) ∫ exp(c E(t)) dt`` per pixel, ``(H, W)`` float64.

    Args:
        events: events on the image grid.
        t_start_us, t_end_us: the exposure; ``t_ref_us`` the reference ``f`` (default middle).
        c: contrast, log units per event.
        integration: ``"exact"`` or ``"discrete"`` (``num_steps`` sub-interval centres).
        weights: ``(E,)`` float weight of each event's polarity; None: 1.
    """
    if integration not in INTEGRATIONS:
        raise ValueError(f"integration must be one of {list(INTEGRATIONS)}, got {integration!r}")
    if integration == "exact":
        return prepare_exposure(events, t_start_us, t_end_us, t_ref_us, weights).mean_exp(c)
    t_s, t_e, f = _check_times(t_start_us, t_end_us, t_ref_us)
    if num_steps < 1:
        raise ValueError(f"num_steps must be >= 1, got {num_steps}")
    centres = t_s + (np.arange(num_steps) + 0.5) * (t_e - t_s) / num_steps
    w = _window_weights(events, weights, t_s, t_e)
    sums = event_sums(events.window(t_s, t_e), f, np.rint(centres).astype(np.int64), w)
    return np.exp(c * sums).mean(axis=0)


# --- energies and the contrast search ---------------------------------------------------------


def total_variation(gray: np.ndarray) -> float:
    """Anisotropic total variation ``mean(|∂x|) + mean(|∂y|)`` of an ``(H, W)`` image."""
    return float(np.abs(np.diff(gray, axis=1)).mean() + np.abs(np.diff(gray, axis=0)).mean())


def gradient_magnitude(gray: np.ndarray) -> np.ndarray:
    """``(H, W)`` central-difference gradient magnitude (edges replicated)."""
    gy, gx = np.gradient(gray)
    return np.hypot(gx, gy)


def normalized_cross_correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two same-shape arrays (0 when either is constant)."""
    a = a - a.mean()
    b = b - b.mean()
    denom = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / denom) if denom > 0 else 0.0


def event_edge_image(
    events: Events, t_ref_us: int, half_width_us: int, weights: np.ndarray | None = None
) -> np.ndarray:
    """``(H, W)`` count of events within ``half_width_us`` of ``t_ref_us`` (where edges are),
    each counted by ``|weight|`` when ``weights`` (``(E,)``) are given."""
    lo, hi = int(t_ref_us) - int(half_width_us), int(t_ref_us) + int(half_width_us) + 1
    near = events.window(lo, hi)
    w = _window_weights(events, weights, lo, hi)
    H, W = events.sensor_size
    counts = np.bincount(_flat_pixel(near), None if w is None else np.abs(w), minlength=H * W)
    return counts.reshape(H, W).astype(np.float64)


@dataclass(frozen=True)
class SharpnessEnergy:
    """The energy of a latent image minimised by the contrast search (module docstring).

    Args:
        kind: ``"tv"``, ``"edge"`` or ``"tv+edge"``.
        edge_image: ``(H, W)`` event-count image near ``f`` (needed by the edge terms).
        tv_scale: TV of the blurred image (the ``"tv+edge"`` normaliser).
        edge_weight: weight of the edge term in ``"tv+edge"``.
    """

    kind: str
    edge_image: np.ndarray | None = None
    tv_scale: float = 1.0
    edge_weight: float = 2.0

    def __call__(self, gray: np.ndarray) -> float:
        """Energy of an ``(H, W)`` gray latent image (lower is sharper)."""
        if self.kind == "tv":
            return total_variation(gray)
        assert self.edge_image is not None
        ncc = normalized_cross_correlation(gradient_magnitude(gray), self.edge_image)
        if self.kind == "edge":
            return -ncc
        return total_variation(gray) / max(self.tv_scale, 1e-12) - self.edge_weight * ncc


def golden_section(fun, low: float, high: float, *, iterations: int = 30) -> float:
    """The minimiser of a unimodal ``fun`` on ``[low, high]`` by golden-section search."""
    a, b = float(low), float(high)
    x1, x2 = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(iterations):
        if f1 <= f2:
            b, x2, f2 = x2, x1, f1
            x1 = b - GOLDEN * (b - a)
            f1 = fun(x1)
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + GOLDEN * (b - a)
            f2 = fun(x2)
    return x1 if f1 <= f2 else x2


def estimate_contrast(
    blurred_linear: np.ndarray,
    exposure: ExposureEvents,
    energy: SharpnessEnergy,
    *,
    c_range: tuple[float, float] = DEFAULT_C_RANGE,
    gamma: float = DEFAULT_GAMMA,
    grid_points: int = 12,
    iterations: int = 20,
    ratio: Callable[[float], np.ndarray] | None = None,
) -> float:
    """The contrast ``c`` in ``c_range`` whose latent image minimises ``energy``.

    A grid of ``grid_points`` values (uniform in ``log c``) picks the bracket of the best one,
    then golden-section search refines inside it.

    Args:
        blurred_linear: ``(H, W)`` or ``(H, W, 3)`` linearised blurred image.
        exposure: :func:`prepare_exposure` of the aligned events.
        energy: the energy of the gray, re-encoded latent image.
        c_range: ``(c_min, c_max)``, ``0 < c_min < c_max``.
        ratio: ``c -> (H, W)`` correction ``L(f) / B`` per pixel; default plain EDI's,
            ``1 / exposure.mean_exp(c)``.
    """
    c_min, c_max = (float(v) for v in c_range)
    if not 0 < c_min < c_max:
        raise ValueError(f"c_range must satisfy 0 < c_min < c_max, got {c_range}")
    gray_linear = blurred_linear @ GRAY_WEIGHTS if blurred_linear.ndim == 3 else blurred_linear

    def cost(c: float) -> float:
        correction = 1.0 / exposure.mean_exp(c) if ratio is None else ratio(c)
        return energy(to_gray(encode(gray_linear * correction, gamma)))

    grid = np.geomspace(c_min, c_max, max(int(grid_points), 3))
    costs = np.array([cost(c) for c in grid])
    best = int(np.argmin(costs))
    low, high = grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)]
    return float(golden_section(cost, low, high, iterations=iterations))


# --- deblurring --------------------------------------------------------------------------------


def frame_times(t_start_us: int, t_end_us: int, num_frames: int) -> np.ndarray:
    """The times of :func:`deblur`'s frames: centres of ``num_frames`` equal parts of the
    exposure, ``(N,)`` int64 (one frame: the middle of the exposure)."""
    if num_frames < 1:
        raise ValueError(f"num_frames must be >= 1, got {num_frames}")
    T = int(t_end_us) - int(t_start_us)
    return np.rint(int(t_start_us) + (np.arange(num_frames) + 0.5) * T / num_frames).astype(
        np.int64
    )


def deblur(
    blurred: np.ndarray,
    events: Events,
    t_start_us: int,
    t_end_us: int,
    *,
    c: float | None = None,
    num_frames: int = 1,
    gamma: float = DEFAULT_GAMMA,
    c_range: tuple[float, float] = DEFAULT_C_RANGE,
    energy: str = "tv+edge",
    edge_weight: float = 2.0,
    integration: str = "exact",
    num_steps: int = 64,
    span_us: tuple[int, int] | None = None,
    max_log_correction: float | None = None,
    weights: np.ndarray | None = None,
    response: LinLogResponse | None = None,
) -> tuple[np.ndarray, float]:
    """Sharp frames from a blurred frame and the events of its exposure (EDI).

    Args:
        blurred: ``(H, W)`` gray or ``(H, W, 3)`` RGB blurred image, float in ``[0, 1]`` (or
            uint8/uint16), exposed over ``[t_start_us, t_end_us)``.
        events: events **on the image grid** (aligned, :func:`evstereo.apps.align_events`),
            sensor ``H`` x ``W``, covering the exposure.
        t_start_us, t_end_us: the exposure, microseconds on the event clock.
        c: contrast (log change per event); None searches it (module docstring).
        num_frames: frames returned, at :func:`frame_times` (one: the exposure's middle ``f``).
        gamma: the camera's response exponent (1 for linear images).
        c_range: the search bracket when ``c`` is None.
        energy: ``"tv"``, ``"edge"`` or ``"tv+edge"``; ``edge_weight`` weighs the edge term.
        integration: ``"exact"`` or ``"discrete"`` with ``num_steps`` sub-intervals.
        span_us: the half-open span ``[lo, hi)`` the events were recorded over; default
            :func:`events_span` (first event, last event + 1). The exposure lies inside it.
        max_log_correction: bound ``m`` on ``|log(L(f) / B)|``, the correction EDI makes at
            a pixel (the denominator is clipped to ``[e^-m, e^m]``); None: unbounded. Events
            moved to a wrong pixel (a disparity error, an occlusion) or noise give a pixel a
            correction far beyond what its blur allows; ``0.6`` (3 thresholds of 0.2) bounds
            them (``docs/applications.md``).
        weights: ``(E,)`` float weight of each event's polarity, as
            :func:`evstereo.apps.gather_events_to_left_subpixel` returns with its events;
            None: every event counts 1.
        response: the event sensor's lin-log response and the cameras' gain ratio
            (:class:`evstereo.apps.edi_response.LinLogResponse`): EDI then solves each
            pixel's latent intensity under that curve (exact integration only); None: a pure
            log response (the EDI paper's model).

    Returns:
        ``frames`` ``(N, H, W)`` or ``(N, H, W, 3)`` float32 in ``[0, 1]``, and ``c``.

    Raises:
        ShapeError: the image is not ``(H, W[, 3])`` of the events' sensor size.
        EventsError: a reversed exposure, or events that do not cover it.
        ValueError: an unknown ``energy`` or ``integration``, or a bad ``c_range``.
    """
    image = check_image(blurred, events.sensor_size, "the blurred image")
    t_s, t_e, f = _check_times(t_start_us, t_end_us, None)
    if energy not in ENERGIES:
        raise ValueError(f"energy must be one of {list(ENERGIES)}, got {energy!r}")
    if integration not in INTEGRATIONS:
        raise ValueError(f"integration must be one of {list(INTEGRATIONS)}, got {integration!r}")
    check_coverage(events_span(events) if span_us is None else span_us, t_s, t_e)
    times = frame_times(t_s, t_e, num_frames)
    linear = linearize(image, gamma)
    exposure = prepare_exposure(events, t_s, t_e, f, weights)
    if response is not None and integration != "exact":
        raise ValueError("a lin-log response needs integration='exact'")

    def correction(c_value: float) -> np.ndarray:
        """``(H, W)`` the per-pixel ratio ``L(f) / B`` of contrast ``c_value``."""
        if response is None:
            return _bounded(1.0 / exposure.mean_exp(c_value), max_log_correction)
        gray = to_gray(linear)
        latent = latent_intensity(exposure, gray, c_value, response)
        return _bounded(latent / np.maximum(gray, 1e-12), max_log_correction)

    if c is None:
        edge = None
        if energy != "tv":
            edge = event_edge_image(events, f, max((t_e - t_s) // 8, 1), weights)
        tv_scale = total_variation(to_gray(image))
        c = estimate_contrast(
            linear,
            exposure,
            SharpnessEnergy(energy, edge, tv_scale, edge_weight),
            c_range=c_range,
            gamma=gamma,
            ratio=correction if response is not None else None,
        )
    c = float(c)
    in_exposure = _window_weights(events, weights, t_s, t_e)
    sums = event_sums(events.window(t_s, t_e), f, times, in_exposure)  # (N, H, W) from f
    if response is not None:
        ratio = correction(c)  # (H, W) L(f) / B
        gray = to_gray(linear)
        latent_gray = np.maximum(gray * ratio, 0.0)
        frames_gray = frames_from_latent(latent_gray, sums, c, response)  # (N, H, W)
        gains = frames_gray / np.maximum(gray, 1e-12)[None]  # L(t) / B per pixel
    else:
        if integration == "exact":
            denom = exposure.mean_exp(c)
        else:
            denom = exposure_mean_exp(events, t_s, t_e, c, t_ref_us=f, integration="discrete",
                                      num_steps=num_steps, weights=weights)  # fmt: skip
        ratio = _bounded(1.0 / denom, max_log_correction)
        gains = ratio[None] * np.exp(c * sums)  # (N, H, W): L(t) / B
    if linear.ndim == 3:
        gains = gains[..., None]
    return encode(linear[None] * gains, gamma), c


def _bounded(ratio: np.ndarray, max_log_correction: float | None) -> np.ndarray:
    """``ratio`` clipped to ``[e^-m, e^m]`` (unchanged when ``m`` is None)."""
    if max_log_correction is None:
        return ratio
    if not max_log_correction > 0:
        raise ValueError(f"max_log_correction must be > 0, got {max_log_correction}")
    return np.clip(ratio, np.exp(-max_log_correction), np.exp(max_log_correction))
