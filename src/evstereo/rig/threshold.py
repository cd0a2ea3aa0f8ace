"""The event camera's contrast threshold, from frames and events on the same pixel grid.

An ideal event pixel fires an ON event each time its log intensity rises by ``C_on`` above its
reference level, an OFF event each time it falls by ``C_off`` below it; the reference then moves
by that step. So between any two frames, per pixel,

    Δlog I  =  C_on · n_on  -  C_off · n_off  +  (e_1 - e_0)      (one threshold: C · (n_on - n_off))

where ``e = log I - ref`` is the pixel's residue, bounded in ``(-C_off, C_on)``. Between two
consecutive frames the counts are small and the residue is not small beside them; worse, it
is correlated with the change (a pixel that reverses direction first crosses a dead band), so
fitting consecutive pairs alone is biased. The fit here uses all frames at once: per pixel,

    log I(t_k)  =  a_pixel + C_on · N_on(t_k) - C_off · N_off(t_k) + e(t_k)

with ``N`` the cumulative counts since the first frame and ``a_pixel`` a per-pixel constant
(removed by subtracting each pixel's mean over the frames). This is the same relation for every
pair of frames ``(i, j)``, not only consecutive ones, so the bounded residue becomes small against
the counts' spread. Pixels whose own slope is more than a factor of 2 from the median pixel's are
left out (hot and dead pixels), saturated samples are masked, and robust least squares (Huber
weights) limits the pull of noise events. On the toy scene of :mod:`evstereo.rig.toy` the
estimate is within a few percent and biased low for large thresholds (few events per pixel),
see ``docs/results/rig.md``.

Use of the estimate:

- the simulator: ``evstereo.sim.EventSimulator`` with this threshold makes synthetic events
  whose density matches the real camera;
- EDI deblurring (``evstereo.apps``): the constant ``c`` of ``L(t) = L(f) exp(c E(t))`` is this
  threshold (EDI otherwise searches it per frame).

The frames must be on the event sensor's pixel grid: a DAVIS's own APS frames, or intensity
frames warped into the event view (rectified and shifted by a known disparity). Their times must
be on the event clock (:mod:`evstereo.rig.sync`). Leak and background-activity events make the
cumulative counts drift; keep the frame span short (seconds) on noisy sensors.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from evstereo.errors import EmptyWindowError, ShapeError
from evstereo.events import Events
from evstereo.rig.frames import Frames, events_between


@dataclass(frozen=True)
class ContrastThreshold:
    """A fitted contrast threshold.

    Attributes:
        threshold: the single threshold ``C`` (log-intensity units) of ``Δ ≈ C (n_on - n_off)``;
            meaningful when ON and OFF thresholds are about equal.
        threshold_on, threshold_off: the separate ON and OFF thresholds, or None when not fitted.
        samples: number of (pixel, frame) samples used.
        residual: robust spread (1.4826 · MAD) of the fit's residue, log units (an ideal
            pixel's residue spreads over about ``(C_on + C_off) / sqrt(12)``).
    """

    threshold: float
    threshold_on: float | None
    threshold_off: float | None
    samples: int
    residual: float

    def to_dict(self) -> dict[str, float | int | None]:
        return asdict(self)


def count_events(events: Events) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel ON and OFF counts, each ``(H, W)`` int64 on the events' sensor grid."""
    H, W = events.sensor_size
    flat = events.y.astype(np.int64) * W + events.x.astype(np.int64)
    on = np.bincount(flat[events.p > 0], minlength=H * W).reshape(H, W)
    off = np.bincount(flat[events.p < 0], minlength=H * W).reshape(H, W)
    return on, off


def _huber_lstsq(
    A: np.ndarray, b: np.ndarray, iterations: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Robust least squares ``A x ≈ b`` (``A`` ``(M, P)``, ``b`` ``(M,)``), Huber weights."""
    w = np.ones(len(b))
    x = np.zeros(A.shape[1])
    for _ in range(iterations):
        sw = np.sqrt(w)
        x = np.linalg.lstsq(A * sw[:, None], b * sw, rcond=None)[0]
        r = b - A @ x
        scale = 1.4826 * np.median(np.abs(r - np.median(r))) + 1e-12
        k = 1.345 * scale
        w = np.where(np.abs(r) <= k, 1.0, k / np.maximum(np.abs(r), 1e-300))
    return x, b - A @ x


def fit_contrast_threshold(
    log_intensity: np.ndarray,
    cum_on: np.ndarray,
    cum_off: np.ndarray,
    *,
    separate: bool = False,
) -> ContrastThreshold:
    """Fit ``log I = a_pixel + C (N_on - N_off)`` (and ``C_on N_on - C_off N_off``) over frames.

    Args:
        log_intensity: ``(K, ...)`` float, log intensity of ``K`` frames per pixel (e.g.
            ``(K, H, W)``); NaN marks samples to leave out (saturated).
        cum_on, cum_off: same shape, cumulative ON and OFF counts from frame 0 to frame ``k``
            (zero at ``k = 0``).
        separate: also fit separate ``C_on`` and ``C_off``.

    Raises:
        ShapeError: the arrays differ in shape or ``K < 2``.
        EmptyWindowError: no pixel has events between valid frames.
    """
    L = np.asarray(log_intensity, dtype=np.float64)
    on = np.asarray(cum_on, dtype=np.float64)
    off = np.asarray(cum_off, dtype=np.float64)
    if not (L.shape == on.shape == off.shape) or L.ndim < 1 or L.shape[0] < 2:
        raise ShapeError(
            f"log_intensity, cum_on, cum_off must share a shape (K >= 2, ...), got {L.shape}, "
            f"{on.shape}, {off.shape}"
        )
    K = L.shape[0]
    L, on, off = L.reshape(K, -1), on.reshape(K, -1), off.reshape(K, -1)  # (K, P)
    valid = np.isfinite(L)
    n = valid.sum(0)
    active = (n >= 2) & (
        np.where(valid, on + off, 0).max(0) > np.where(valid, on + off, np.inf).min(0)
    )

    def demean(a: np.ndarray) -> np.ndarray:
        a = np.where(valid, a, 0.0)
        mean = a.sum(0) / np.maximum(n, 1)
        return (a - mean)[:, active][valid[:, active]]

    if not np.any(active):
        raise EmptyWindowError("no pixel has events between two valid frames")
    # Leave out pixels whose own slope disagrees with the others by more than a factor of 2
    # (hot pixels: many events, no change; dead pixels: change, no events).
    net_c = np.where(valid, on - off, 0.0) - np.where(valid, on - off, 0.0).sum(0) / np.maximum(
        n, 1
    )
    L_c = np.where(valid, L, 0.0) - np.where(valid, L, 0.0).sum(0) / np.maximum(n, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = (np.where(valid, net_c * L_c, 0).sum(0)) / np.where(valid, net_c**2, 0).sum(0)
    typical = np.nanmedian(np.where(active, slope, np.nan))
    if np.isfinite(typical) and typical > 0:
        with np.errstate(invalid="ignore", divide="ignore"):
            active &= np.abs(np.log(slope / typical)) < np.log(2.0)
    if not np.any(active):
        raise EmptyWindowError("no pixel's events agree with its log-intensity change")
    b, x_on, x_off = demean(L), demean(on), demean(off)
    (c,), residual = _huber_lstsq((x_on - x_off)[:, None], b)
    c_on = c_off = None
    if separate:
        (c_on, c_off), _ = _huber_lstsq(np.stack([x_on, -x_off], 1), b)
        c_on, c_off = float(c_on), float(c_off)
    spread = float(1.4826 * np.median(np.abs(residual - np.median(residual))))
    return ContrastThreshold(float(c), c_on, c_off, int(b.size), spread)


def estimate_contrast_threshold(
    frames: Frames,
    events: Events,
    *,
    eps: float = 1e-3,
    separate: bool = False,
    saturation: tuple[float, float] = (0.02, 0.98),
) -> ContrastThreshold:
    """The contrast threshold that best explains the frames' log changes by the events.

    Args:
        frames: gray frames ``(H, W)`` in [0, 1] on the event sensor's grid, times on the event
            clock; the events of each step are :func:`~evstereo.rig.frames.events_between`
            frames ``k`` and ``k + 1``.
        events: the event stream, sensor ``H`` x ``W``.
        eps: added to intensities before the log (the simulator's log offset).
        separate: also fit separate ON/OFF thresholds.
        saturation: samples darker or brighter than these are left out.

    Raises:
        ShapeError: a frame's size differs from the sensor size.
        EmptyWindowError: fewer than two frames, or no usable pixel.
    """
    if len(frames) < 2:
        raise EmptyWindowError(f"need at least two frames, got {len(frames)}")
    H, W = events.sensor_size
    logs = np.empty((len(frames), H, W))
    cum_on = np.zeros((len(frames), H, W))
    cum_off = np.zeros((len(frames), H, W))
    for k in range(len(frames)):
        image = np.asarray(frames.image(k), dtype=np.float64)
        if image.shape != (H, W):
            raise ShapeError(
                f"frames must be gray {H}x{W} images on the event sensor grid, frame {k} is "
                f"{image.shape}"
            )
        ok = (image > saturation[0]) & (image < saturation[1])
        logs[k] = np.where(ok, np.log(image + eps), np.nan)
        if k > 0:
            on, off = count_events(events_between(events, frames, k - 1))
            cum_on[k], cum_off[k] = cum_on[k - 1] + on, cum_off[k - 1] + off
    return fit_contrast_threshold(logs, cum_on, cum_off, separate=separate)
