"""Shared fixtures: seeded generators, synthetic events, the shared real data folder, one torch
thread."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from evstereo.events import Events
from evstereo.testing import random_events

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


@pytest.fixture
def events(rng: np.random.Generator) -> Events:
    return random_events(rng)


@pytest.fixture
def one_thread():
    """One torch intra-op thread for the test, restored afterwards: the tiny nets gain nothing
    from threads, and on the shared 2-core machine two spinning threads made them 10-20x slower."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
