"""Frame interpolation between two intensity frames with the events between them.

From each key frame the events carry the image forward or backward in time (EDI's model,
:mod:`evstereo.apps.edi`):

    L_0(t) = L(t_0) · exp(c · E(t_0 -> t)),        L_1(t) = L(t_1) · exp(-c · E(t -> t_1)),

in linear intensity (the frames are linearised with ``gamma`` first, as in EDI). Each estimate
accumulates the events' quantisation error (up to ``c`` in log units per pixel) the farther it
is carried, so the two are blended by time distance,

    L(t) = (1 - w) · L_0(t) + w · L_1(t),          w = (t - t_0) / (t_1 - t_0),

which returns the key frames exactly at ``t_0`` and ``t_1``. ``c`` is given, or fitted to the
two frames with :func:`evstereo.rig.threshold.fit_contrast_threshold` (least squares of the
per-pixel log change of the linear luminance against the net event count, robust weights,
saturated pixels left out).

Glossary: ``N`` frames, ``H``, ``W`` rows and columns.
"""

from __future__ import annotations

import numpy as np

from evstereo.apps.edi import (
    DEFAULT_GAMMA,
    check_coverage,
    check_image,
    encode,
    event_sums,
    events_span,
    linearize,
    to_gray,
)
from evstereo.errors import EventsError, ShapeError
from evstereo.events import Events


def fit_contrast(
    frame0_linear: np.ndarray,
    frame1_linear: np.ndarray,
    events: Events,
    *,
    saturation: tuple[float, float] = (0.02, 0.98),
    eps: float = 1e-3,
    weights: np.ndarray | None = None,
) -> float:
    """The contrast ``c`` that best explains ``log L_1 - log L_0`` by the net event count.

    Args:
        frame0_linear, frame1_linear: ``(H, W)`` or ``(H, W, 3)`` linear intensities.
        events: the events between the two frames, on their grid.
        weights: ``(E,)`` float weight of each event (sub-pixel alignment); None: 1.

    Raises:
        EmptyWindowError: no usable pixel (no events, or all saturated).
    """
    from evstereo.rig.threshold import count_events, fit_contrast_threshold

    g0, g1 = to_gray(frame0_linear), to_gray(frame1_linear)
    logs = np.log(np.stack([g0, g1]) + eps)
    bad = np.stack([(g < saturation[0]) | (g > saturation[1]) for g in (g0, g1)])
    logs[bad] = np.nan
    if weights is None:
        on, off = count_events(events)
    else:
        H, W = events.sensor_size
        flat = events.y.astype(np.int64) * W + events.x.astype(np.int64)
        w = np.asarray(weights, dtype=np.float64)
        on, off = (np.bincount(flat, np.where(sign * events.p > 0, w, 0.0), minlength=H * W)
                   .reshape(H, W) for sign in (1, -1))  # fmt: skip
    zeros = np.zeros_like(on)
    return fit_contrast_threshold(logs, np.stack([zeros, on]), np.stack([zeros, off])).threshold


def interpolate(
    frame0: np.ndarray,
    frame1: np.ndarray,
    t0_us: int,
    t1_us: int,
    events: Events,
    times_us: np.ndarray,
    *,
    c: float | None = None,
    gamma: float = DEFAULT_GAMMA,
    span_us: tuple[int, int] | None = None,
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Frames at ``times_us`` between two sharp frames, from the events between them.

    Args:
        frame0, frame1: ``(H, W)`` or ``(H, W, 3)`` frames at ``t0_us`` and ``t1_us``, float in
            ``[0, 1]`` (or uint8/uint16).
        t0_us, t1_us: their times, microseconds on the event clock, ``t0 < t1``.
        events: events **on the frames' grid** (aligned), sensor ``H`` x ``W``.
        times_us: ``(N,)`` times in ``[t0, t1]``.
        c: contrast (log change per event); None fits it to the two frames (:func:`fit_contrast`).
        gamma: the camera's response exponent (1 for linear frames).
        span_us: the half-open span ``[lo, hi)`` the events were recorded over (default:
            first event, last event + 1); it must cover ``[t0, t1)``.
        weights: ``(E,)`` float weight of each event's polarity, as
            :func:`evstereo.apps.gather_events_to_left_subpixel` returns; None: 1.

    Returns:
        ``frames`` ``(N, H, W)`` or ``(N, H, W, 3)`` float32 in ``[0, 1]``, and ``c``.

    Raises:
        ShapeError: the frames differ in shape or from the events' sensor size.
        EventsError: ``t1 <= t0``, times outside ``[t0, t1]``, or events that do not cover it.
    """
    f0 = check_image(frame0, events.sensor_size, "frame0")
    f1 = check_image(frame1, events.sensor_size, "frame1")
    if f0.shape != f1.shape:
        raise ShapeError(f"frame0 and frame1 differ in shape: {f0.shape} and {f1.shape}")
    t0, t1 = int(t0_us), int(t1_us)
    if t1 <= t0:
        raise EventsError(f"t1 must come after t0, got t0={t0} us, t1={t1} us")
    times = np.asarray(times_us, dtype=np.int64).reshape(-1)
    if times.size and (times.min() < t0 or times.max() > t1):
        raise EventsError(
            f"interpolation times must lie in [{t0}, {t1}] us, got [{times.min()}, {times.max()}]"
        )
    check_coverage(events_span(events) if span_us is None else span_us, t0, t1)
    between = events.window(t0, t1 + 1)  # L(t1) includes the events at t1 (right-continuous)
    w_between = None
    if weights is not None:
        w_all = np.asarray(weights, dtype=np.float64)
        if w_all.shape != (len(events),):
            raise ShapeError(f"weights must be (E,) = ({len(events)},), one per event, got "
                             f"{w_all.shape}")  # fmt: skip
        i, j = events.index_range(t0, t1 + 1)
        w_between = w_all[i:j]
    lin0, lin1 = linearize(f0, gamma), linearize(f1, gamma)
    if c is None:
        c = fit_contrast(lin0, lin1, between, weights=w_between)
    c = float(c)
    forward = np.exp(c * event_sums(between, t0, times, w_between))  # (N, H, W): L(t) / L(t0)
    backward = np.exp(c * event_sums(between, t1, times, w_between))  # (N, H, W): L(t) / L(t1)
    w = ((times - t0) / (t1 - t0)).reshape(-1, 1, 1)  # (N, 1, 1)
    if f0.ndim == 3:
        forward, backward, w = forward[..., None], backward[..., None], w[..., None]
    frames = (1.0 - w) * lin0[None] * forward + w * lin1[None] * backward
    return encode(frames, gamma), c
