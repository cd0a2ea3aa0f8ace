"""MVSEC reader on a tiny file in the exact layout; stats.describe."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from evstereo.errors import FormatError
from evstereo.events import Events
from evstereo.events.io import detect_format, read
from evstereo.events.stats import EventStats, describe
from evstereo.testing import random_events


def _write_mvsec(path, left: Events, right: Events) -> None:
    """A file in MVSEC's layout: davis/{left,right}/events, (E, 4) float64 [x, y, t s, p ±1]."""
    with h5py.File(path, "w") as f:
        for camera, ev in (("left", left), ("right", right)):
            rows = np.stack([ev.x, ev.y, ev.t / 1e6, ev.p], axis=1).astype(np.float64)
            f[f"davis/{camera}/events"] = rows


def test_mvsec_cameras_and_window(tmp_path, rng):
    left = random_events(rng, 200, height=260, width=346).shifted(1_504_000_000_000_000)
    right = random_events(rng, 150, height=260, width=346).shifted(1_504_000_000_000_000)
    path = tmp_path / "indoor_flying1_data.hdf5"
    _write_mvsec(path, left, right)
    assert detect_format(path) == "mvsec"
    got = read(path)
    assert got.sensor_size == (260, 346)
    assert got.equals(left)
    assert read(path, camera="right").equals(right)
    t0 = int(left.t[50])
    assert read(path, t_start_us=t0, t_end_us=t0 + 5000).equals(left.window(t0, t0 + 5000))
    with pytest.raises(FormatError, match="camera must be one of"):
        read(path, camera="middle")


def test_describe_known_values():
    ev = Events(
        x=[0, 1, 2, 3], y=[0] * 4, t=[0, 1000, 2000, 2_000_000], p=[1, -1, 1, 1], height=1, width=4
    )
    s = describe(ev)
    assert s == EventStats(
        count=4,
        height=1,
        width=4,
        t_start_us=0,
        t_end_us=2_000_000,
        duration_s=2.0,
        rate_ev_per_s=2.0,
        on_fraction=0.75,
    )
    assert s.to_dict()["on_fraction"] == 0.75


def test_describe_empty_and_single():
    empty = describe(Events.empty(3, 4))
    assert empty.count == 0 and empty.t_start_us is None and empty.rate_ev_per_s is None
    assert empty.on_fraction is None and empty.duration_s == 0.0
    one = describe(Events(x=[0], y=[0], t=[7], p=[-1], height=1, width=1))
    assert one.t_start_us == one.t_end_us == 7 and one.on_fraction == 0.0
    assert one.rate_ev_per_s is None


def test_describe_real_evt2(shared_data):
    s = describe(read(shared_data / "real-events" / "evt2_sample.raw"))
    assert (s.height, s.width) == (480, 640)
    assert math.isclose(s.duration_s, 0.05, rel_tol=0.01)
    assert 10e6 < s.rate_ev_per_s < 11e6 and 0.0 < s.on_fraction < 1.0
