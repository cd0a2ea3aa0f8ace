"""Fixtures of the apps tests: an ideal blur case whose exact EDI answer is known."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from evstereo.events import Events


@dataclass(frozen=True)
class IdealCase:
    """A moving texture whose log intensity is exactly ``log(base) + c * level``.

    Each pixel's intensity is piecewise constant in time and changes only when an event is
    emitted (one event per level step), so EDI with the true ``c`` is exact.

    Attributes:
        linear: ``(K, H, W)`` linear intensity on the time steps ``times`` (value on
            ``[times[k], times[k + 1])``).
        times: ``(K,)`` int64 microseconds.
        events: the ideal events.
        blurred: ``(H, W)`` mean of ``linear`` over ``[t_start, t_end)``.
        c: the true contrast.
    """

    linear: np.ndarray
    times: np.ndarray
    events: Events
    blurred: np.ndarray
    c: float
    t_start: int
    t_end: int

    def at(self, t_us: int) -> np.ndarray:
        """``(H, W)`` linear intensity at ``t_us`` (right-continuous)."""
        k = int(np.searchsorted(self.times, t_us, side="right")) - 1
        return self.linear[k]


def make_ideal_case(
    c: float = 0.2,
    height: int = 16,
    width: int = 64,
    speed_px_s: float = 60.0,
    t_end: int = 100_000,
    step_us: int = 50,
    seed: int = 0,
) -> IdealCase:
    rng = np.random.default_rng(seed)
    widths = rng.integers(2, 7, size=128)
    levels = np.repeat(rng.integers(0, 6, size=128), widths)  # (L,) level of each texel
    row_offset = rng.integers(0, 50, size=height)
    times = np.arange(0, t_end + 1, step_us, dtype=np.int64)  # (K,)
    shift = np.floor(speed_px_s * times * 1e-6).astype(np.int64)
    cols = np.arange(width)
    index = cols[None, None, :] + row_offset[None, :, None] - shift[:, None, None]
    n = levels[index % len(levels)]  # (K, H, W)
    linear = 0.05 * np.exp(c * n)
    step = np.diff(n, axis=0)  # (K-1, H, W), the change at times[1:]
    k, y, x = np.nonzero(step)
    reps = np.repeat(np.arange(len(k)), np.abs(step[k, y, x]))
    t = times[1:][k[reps]]
    order = np.argsort(t, kind="stable")
    events = Events(
        x=x[reps][order],
        y=y[reps][order],
        t=t[order],
        p=np.sign(step[k, y, x])[reps][order],
        height=height,
        width=width,
    )
    return IdealCase(linear, times, events, linear[:-1].mean(axis=0), c, 0, t_end)


@pytest.fixture
def ideal_case() -> IdealCase:
    return make_ideal_case()
