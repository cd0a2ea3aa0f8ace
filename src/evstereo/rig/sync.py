"""The offset between the event camera's clock and the frame camera's clock.

Convention: ``offset_us`` is what to add to event times to put them on the frame clock,
``t_frame_clock = t_event_clock + offset_us``; equivalently ``frames.shifted(-offset_us)`` puts
frames on the event clock (then slice with :mod:`evstereo.rig.frames`).

Two estimators:

- :func:`offset_from_triggers` — the event camera recorded trigger pulses (one per exposure) and
  the frame camera its frame times: match the two sequences, robust to missing triggers.
- :func:`offset_from_activity` — no triggers: cross-correlate the event rate with the
  frame-difference energy (``sum |log I_{k+1} - log I_k|``). Both are resampled on one grid, the
  frame intervals: for each candidate offset, the events counted in each frame interval. The
  peak is refined by a parabola through its neighbours (sub-sample). Works when the scene's
  activity varies irregularly in time (motion, flicker, camera shake); a steady scene gives a
  flat correlation and a low confidence.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from evstereo.errors import EmptyWindowError, EventsError
from evstereo.events import Events
from evstereo.rig.frames import Frames


@dataclass(frozen=True)
class ClockOffset:
    """An estimated clock offset.

    Attributes:
        offset_us: add to event times to get frame-clock times, µs (float, sub-µs precision).
        confidence: in [0, 1]. Triggers: fraction of triggers matched to a frame. Activity: the
            normalised (Pearson) correlation at the peak, clipped to [0, 1].
        ambiguity: how close the best competing candidate comes, in [0, 1]; near 1 means the
            answer could be another one. Triggers: the RMS spread of the winner's matched
            differences over the runner-up's (among offsets matching at least 90% as many
            triggers); activity: the highest correlation farther than two frame periods from
            the peak over the peak.
        method: ``"triggers"`` or ``"activity"``.
        matched: triggers matched, or frame intervals used.
        residual_us: RMS of the matched trigger-to-frame differences after the offset (triggers),
            or the grid step of the fine search (activity).
    """

    offset_us: float
    confidence: float
    ambiguity: float
    method: str
    matched: int
    residual_us: float

    def to_dict(self) -> dict[str, float | int | str]:
        return asdict(self)


def _sorted_times(values: np.ndarray, what: str, minimum: int) -> np.ndarray:
    t = np.asarray(values, dtype=np.float64).reshape(-1)
    if t.size < minimum:
        raise EventsError(f"{what}: need at least {minimum} timestamps, got {t.size}")
    if np.any(np.diff(t) < 0):
        raise EventsError(f"{what} must be sorted in time")
    return t


def _match_counts(
    trig: np.ndarray, frames: np.ndarray, offsets: np.ndarray, tol: float
) -> np.ndarray:
    """For each offset ``(C,)``, how many triggers have a frame within ``tol`` after shifting."""
    counts = np.empty(len(offsets), dtype=np.int64)
    chunk = max(1, 2_000_000 // max(1, len(trig)))
    for s in range(0, len(offsets), chunk):
        q = trig[None, :] + offsets[s : s + chunk, None]  # (c, n)
        j = np.clip(np.searchsorted(frames, q), 1, len(frames) - 1)
        nearest = np.minimum(np.abs(frames[j] - q), np.abs(frames[j - 1] - q))
        counts[s : s + chunk] = (nearest <= tol).sum(1)
    return counts


def offset_from_triggers(
    trigger_t_us: np.ndarray,
    frame_t_us: np.ndarray,
    *,
    tolerance_us: float | None = None,
    max_abs_offset_us: float | None = None,
    n_anchor: int = 8,
) -> ClockOffset:
    """Clock offset from trigger times (event clock) and frame times (frame clock).

    Candidate offsets pair each of the first ``n_anchor`` triggers with every frame; each is
    scored by the number of triggers that land within ``tolerance_us`` of a frame; the winner
    is refined to the median of its matched differences. A missing trigger (or frame) only
    lowers the count by one.

    Args:
        trigger_t_us: ``(M,)`` sorted trigger times on the event camera's clock, µs.
        frame_t_us: ``(N,)`` sorted frame times on the frame camera's clock, µs (the instant the
            trigger marks, usually the exposure start).
        tolerance_us: match radius; default a quarter of the median frame period.
        max_abs_offset_us: only consider offsets with ``|offset| <=`` this.

    Returns:
        :class:`ClockOffset` with ``method="triggers"``.

    Raises:
        EventsError: fewer than two triggers or frames, unsorted times, or no candidate offset
            within ``max_abs_offset_us``.
    """
    trig = _sorted_times(trigger_t_us, "trigger times", 2)
    frames = _sorted_times(frame_t_us, "frame times", 2)
    period = float(np.median(np.diff(frames)))
    tol = 0.25 * period if tolerance_us is None else float(tolerance_us)
    offsets = (frames[None, :] - trig[: min(n_anchor, len(trig)), None]).reshape(-1)
    if max_abs_offset_us is not None:
        offsets = offsets[np.abs(offsets) <= max_abs_offset_us]
        if offsets.size == 0:
            raise EventsError(
                f"no trigger-frame pairing gives an offset within ±{max_abs_offset_us} us"
            )
    counts = _match_counts(trig, frames, offsets, tol)
    # Distinct candidates with nearly the best count; the winner has the smallest spread of
    # matched differences (with a lost first pulse, a shift by one period can match as many
    # triggers; its differences then spread by the period's jitter).
    order = np.argsort(-counts, kind="stable")
    picked: list[tuple[float, float, int]] = []  # (robust spread, offset, matched)
    for index in order:
        if counts[index] < 0.9 * counts[order[0]] or len(picked) >= 16:
            break
        if any(abs(offsets[index] - o) <= tol for _, o, _ in picked):
            continue
        q = trig + offsets[index]
        j = np.clip(np.searchsorted(frames, q), 1, len(frames) - 1)
        j = np.where(np.abs(frames[j - 1] - q) < np.abs(frames[j] - q), j - 1, j)
        diff = frames[j] - trig
        matched = np.abs(diff - offsets[index]) <= tol
        centre = float(np.median(diff[matched]))
        spread = float(np.sqrt(np.mean((diff[matched] - centre) ** 2)))
        picked.append((spread - 1e-9 * matched.sum(), centre, int(matched.sum())))
    picked.sort()
    residual, offset, n_matched = picked[0]
    residual = max(residual, 0.0)
    # +1 us: two candidates that both match perfectly are fully ambiguous (1), not 0/0.
    ambiguity = (residual + 1.0) / (max(picked[1][0], 0.0) + 1.0) if len(picked) > 1 else 0.0
    return ClockOffset(
        offset_us=offset,
        confidence=n_matched / min(len(trig), len(frames)),
        ambiguity=float(min(ambiguity, 1.0)),
        method="triggers",
        matched=n_matched,
        residual_us=residual,
    )


def frame_difference_energy(frames: Frames, *, eps: float = 1e-3) -> np.ndarray:
    """``(N - 1,)`` float64 mean ``|log(I_{k+1} + eps) - log(I_k + eps)|`` over pixels, for
    each consecutive pair of frame images (gray ``(H, W)`` or RGB, averaged to gray)."""
    if len(frames) < 3:
        raise EventsError(
            f"the activity method needs at least 3 frames with images, got {len(frames)}"
        )
    energy = np.empty(len(frames) - 1)
    previous = None
    for k in range(len(frames)):
        image = np.asarray(frames.image(k), dtype=np.float64)
        if image.ndim == 3:
            image = image.mean(axis=2)
        log = np.log(image + eps)
        if previous is not None:
            energy[k - 1] = float(np.abs(log - previous).mean())
        previous = log
    return energy


def _interval_correlation(
    t_events: np.ndarray, edges: np.ndarray, energy_rate: np.ndarray, offsets: np.ndarray
) -> np.ndarray:
    """Pearson correlation, per offset ``(L,)``, between the event rate in each frame interval
    (edges ``(K+1,)`` on the frame clock, moved to the event clock) and ``energy_rate`` ``(K,)``."""
    widths = np.diff(edges)
    lo, hi = t_events[0], t_events[-1]
    out = np.full(len(offsets), -1.0)
    chunk = max(1, 2_000_000 // len(edges))
    for s in range(0, len(offsets), chunk):
        q = edges[None, :] - offsets[s : s + chunk, None]  # (c, K+1) on the event clock
        counts = np.diff(np.searchsorted(t_events, q), axis=1).astype(np.float64)
        rate = counts / widths
        valid = (q[:, :-1] >= lo) & (q[:, 1:] <= hi)  # intervals inside the event stream
        n = valid.sum(1)
        e = np.where(valid, energy_rate[None, :], 0.0)
        r = np.where(valid, rate, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            me, mr = e.sum(1) / n, r.sum(1) / n
            de, dr = np.where(valid, e - me[:, None], 0.0), np.where(valid, r - mr[:, None], 0.0)
            corr = (de * dr).sum(1) / np.sqrt((de**2).sum(1) * (dr**2).sum(1))
        corr[(n < max(3, len(widths) // 2)) | ~np.isfinite(corr)] = -1.0
        out[s : s + chunk] = corr
    return out


def offset_from_activity(
    events: Events,
    frames: Frames,
    *,
    max_abs_offset_us: float | None = None,
    step_us: float | None = None,
    eps: float = 1e-3,
) -> ClockOffset:
    """Clock offset from the correlation of event rate and frame-difference energy.

    A coarse search (half a frame period) over every offset that overlaps at least half the
    frames with the event stream (or ``|offset| <= max_abs_offset_us``), then a fine one
    (``step_us``, default a twentieth of the period) around the best, then a parabola through
    the peak and its neighbours.

    Args:
        events: the event camera's stream (its own clock).
        frames: frames with images (frame clock); reference times :attr:`Frames.t_us`.

    Returns:
        :class:`ClockOffset` with ``method="activity"``. Its accuracy is a fraction of a frame
        period when the activity varies on that time scale (see ``docs/results/rig.md``).

    Raises:
        EmptyWindowError: no events.
        EventsError: fewer than 3 frames, or no offset overlaps the two recordings.
    """
    if len(events) < 2:
        raise EmptyWindowError("the activity method needs events; the stream is empty")
    energy = frame_difference_energy(frames, eps=eps)
    edges = frames.t_us.astype(np.float64)
    widths = np.diff(edges)
    if np.any(widths <= 0):
        raise EventsError("frame reference times must be strictly increasing")
    energy_rate = energy / widths
    period = float(np.median(widths))
    t_ev = events.t.astype(np.float64)
    span_f, span_e = edges[-1] - edges[0], t_ev[-1] - t_ev[0]
    half = 0.5 * min(span_f, span_e)
    lo, hi = edges[0] - t_ev[-1] + half, edges[-1] - t_ev[0] - half
    if max_abs_offset_us is not None:
        lo, hi = max(lo, -max_abs_offset_us), min(hi, max_abs_offset_us)
    if hi < lo:
        raise EventsError(
            "the frames and the events do not overlap in time for any allowed offset "
            f"(frames span {span_f:.0f} us, events {span_e:.0f} us)"
        )
    coarse = np.arange(lo, hi + 0.5 * period, 0.5 * period)
    corr_c = _interval_correlation(t_ev, edges, energy_rate, coarse)
    c0 = coarse[int(np.argmax(corr_c))]
    step = period / 20.0 if step_us is None else float(step_us)
    fine = np.arange(c0 - period, c0 + period + step, step)
    corr_f = _interval_correlation(t_ev, edges, energy_rate, fine)
    k = int(np.argmax(corr_f))
    offset = float(fine[k])
    if 0 < k < len(fine) - 1:
        a, b, c = corr_f[k - 1], corr_f[k], corr_f[k + 1]
        denom = a - 2 * b + c
        if denom < 0:
            offset += step * 0.5 * (a - c) / denom
    peak = float(corr_f[k])
    far = corr_c[np.abs(coarse - offset) > 2 * period]
    second = float(far.max()) if far.size else -1.0
    return ClockOffset(
        offset_us=offset,
        confidence=float(np.clip(peak, 0.0, 1.0)),
        ambiguity=float(np.clip(second / peak, 0.0, 1.0)) if peak > 0 else 1.0,
        method="activity",
        matched=int(len(widths)),
        residual_us=step,
    )


def estimate_offset(
    events: Events,
    frames: Frames,
    *,
    triggers_us: np.ndarray | None = None,
    max_abs_offset_us: float | None = None,
) -> ClockOffset:
    """Triggers when given (matched to the frames' exposure starts), activity otherwise."""
    if triggers_us is not None and len(triggers_us) >= 2:
        return offset_from_triggers(
            triggers_us, frames.t_start_us, max_abs_offset_us=max_abs_offset_us
        )
    return offset_from_activity(events, frames, max_abs_offset_us=max_abs_offset_us)
