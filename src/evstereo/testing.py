"""Helpers for tests of code that uses evstereo: seeded synthetic events."""

from __future__ import annotations

import numpy as np

from evstereo.events import Events


def random_events(
    rng: np.random.Generator,
    n: int = 1000,
    height: int = 20,
    width: int = 30,
    span_us: int = 50_000,
) -> Events:
    """``n`` uniformly random events, sorted by time, on a ``height`` x ``width`` sensor.

    Examples:
        >>> ev = random_events(np.random.default_rng(0), n=10)
        >>> len(ev), ev.sensor_size
        (10, (20, 30))
    """
    t = np.sort(rng.integers(0, span_us, n)).astype(np.int64)
    return Events(
        x=rng.integers(0, width, n),
        y=rng.integers(0, height, n),
        t=t,
        p=rng.choice(np.array([-1, 1], dtype=np.int8), n),
        height=height,
        width=width,
    )
