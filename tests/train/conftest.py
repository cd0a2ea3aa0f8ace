"""Fixtures of the training tests: a tiny synthetic data set (one torch thread: tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """2 sequences x 3 frames at 32x48 (6 samples), generated once per session."""
    from evstereo.sim.dataset import SimConfig, generate_dataset

    out = tmp_path_factory.mktemp("tiny_stereo")
    config = SimConfig(
        name="tiny",
        family="pretrain",
        sequences=2,
        frames=3,
        height=32,
        width=48,
        seed=5,
        preview=False,
    )
    generate_dataset(config, out)
    return out
