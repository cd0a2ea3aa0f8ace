"""Summary statistics of an event stream (what ``evstereo info`` prints)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from evstereo.events.container import Events


@dataclass(frozen=True)
class EventStats:
    """Facts about one stream.

    Attributes:
        count: number of events ``E``.
        height, width: sensor size in pixels.
        t_start_us, t_end_us: first and last event time in microseconds (None when empty).
        duration_s: ``(t_end_us - t_start_us) / 1e6``; 0.0 for fewer than two events.
        rate_ev_per_s: ``count / duration_s``; None when the duration is 0.
        on_fraction: share of ON (+1) events in [0, 1]; None when empty.
    """

    count: int
    height: int
    width: int
    t_start_us: int | None
    t_end_us: int | None
    duration_s: float
    rate_ev_per_s: float | None
    on_fraction: float | None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def describe(events: Events) -> EventStats:
    """Count, sensor size, time span, rate and polarity balance of ``events``.

    Examples:
        >>> ev = Events(x=[0, 1, 2], y=[0, 0, 1], t=[0, 500_000, 1_000_000], p=[1, 1, -1],
        ...             height=2, width=3)
        >>> s = describe(ev)
        >>> s.count, s.duration_s, s.rate_ev_per_s, round(s.on_fraction, 3)
        (3, 1.0, 3.0, 0.667)
    """
    n = len(events)
    duration_s = events.duration_us / 1e6
    return EventStats(
        count=n,
        height=events.height,
        width=events.width,
        t_start_us=int(events.t[0]) if n else None,
        t_end_us=int(events.t[-1]) if n else None,
        duration_s=duration_s,
        rate_ev_per_s=n / duration_s if duration_s > 0 else None,
        on_fraction=float(np.count_nonzero(events.p > 0)) / n if n else None,
    )
