"""Shared fixtures: seeded generators, synthetic events, the shared real data folder, one torch
thread, and ``load_script`` (a script under ``scripts/`` as a module)."""

from __future__ import annotations

import importlib.util
import os
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from evstereo.events import Events
from evstereo.testing import random_events

ROOT = Path(__file__).resolve().parents[1]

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


def _import_script(stem: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(stem, ROOT / "scripts" / f"{stem}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(stem, module)  # a script's dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def load_script() -> Callable[[str], ModuleType]:
    """``load_script(stem)``: ``scripts/<stem>.py`` imported as the module ``<stem>``."""
    return _import_script
