"""Shared fixtures: seeded generators, synthetic events, the shared real data folder."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from evstereo.events import Events

SHARED_DATA = Path(
    os.environ.get("EVSTEREO_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


@pytest.fixture
def shared_data() -> Path:
    """The ../shared/data folder; tests using it skip when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data folder {SHARED_DATA} is absent")
    return SHARED_DATA


def random_events(
    rng: np.random.Generator,
    n: int = 1000,
    height: int = 20,
    width: int = 30,
    span_us: int = 50_000,
) -> Events:
    """``n`` uniformly random events, sorted by time, on a ``height`` x ``width`` sensor."""
    t = np.sort(rng.integers(0, span_us, n)).astype(np.int64)
    return Events(
        x=rng.integers(0, width, n),
        y=rng.integers(0, height, n),
        t=t,
        p=rng.choice(np.array([-1, 1], dtype=np.int8), n),
        height=height,
        width=width,
    )


@pytest.fixture
def events(rng: np.random.Generator) -> Events:
    return random_events(rng)
