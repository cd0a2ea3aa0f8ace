"""Write-then-read round trips for every format with a writer, windows, DSEC internals."""

from __future__ import annotations

import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import EventsError
from evstereo.events import Events
from evstereo.events.io import (
    FORMATS,
    DsecEventsFile,
    detect_format,
    read,
    write,
    write_dsec,
    write_dsec_events,
)
from evstereo.events.io.dsec import ms_to_idx
from evstereo.testing import random_events

WRITABLE = {"dsec": ".h5", "event_utils": ".h5", "text": ".txt", "npy": ".npy", "npz": ".npz"}


@st.composite
def event_streams(draw, max_events: int = 60) -> Events:
    n = draw(st.integers(0, max_events))
    height = draw(st.integers(1, 40))
    width = draw(st.integers(1, 40))
    start = draw(st.integers(0, 10**12))
    steps = draw(st.lists(st.integers(0, 5000), min_size=n, max_size=n))
    x = draw(st.lists(st.integers(0, width - 1), min_size=n, max_size=n))
    y = draw(st.lists(st.integers(0, height - 1), min_size=n, max_size=n))
    p = draw(st.lists(st.sampled_from([-1, 1]), min_size=n, max_size=n))
    t = start + np.cumsum(np.asarray(steps, dtype=np.int64))
    return Events(
        x=np.asarray(x, dtype=np.int64),
        y=np.asarray(y, dtype=np.int64),
        t=t,
        p=np.asarray(p, dtype=np.int8),
        height=height,
        width=width,
    )


def test_every_writable_format_is_registered():
    assert {n for n, f in FORMATS.items() if f.writer is not None} == set(WRITABLE)


@pytest.mark.parametrize("name", sorted(WRITABLE))
@settings(max_examples=15, deadline=None)
@given(events=event_streams())
def test_round_trip(name: str, events: Events):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"ev{WRITABLE[name]}"
        assert write(events, path, format=name) == name
        assert detect_format(path) == name or name == "text"
        # npy stores no sensor size: pass it
        size = {"height": events.height, "width": events.width} if name == "npy" else {}
        back = read(path, format=name, **size)
        assert back.equals(events), (events, back)
        assert back.t.dtype == np.int64 and back.p.dtype == np.int8


@pytest.mark.parametrize("name", sorted(WRITABLE))
@settings(max_examples=10, deadline=None)
@given(events=event_streams(), a=st.floats(0, 1), b=st.floats(0, 1))
def test_window_round_trip(name: str, events: Events, a: float, b: float):
    span = (events.t[0], events.t[-1] + 1) if len(events) else (0, 10)
    lo = int(span[0] + min(a, b) * (span[1] - span[0]))
    hi = int(span[0] + max(a, b) * (span[1] - span[0]))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"ev{WRITABLE[name]}"
        write(events, path, format=name)
        back = read(
            path,
            format=name,
            t_start_us=lo,
            t_end_us=hi,
            height=events.height,
            width=events.width,
        )
    expected = events.window(lo, hi)
    assert back.equals(expected)
    assert np.all((back.t >= lo) & (back.t < hi))


@settings(max_examples=25, deadline=None)
@given(
    events=event_streams(max_events=200), a=st.integers(-3000, 3_000_000), d=st.integers(0, 9000)
)
def test_dsec_file_window_matches_in_memory(events: Events, a: int, d: int):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "ev.h5"
        write_dsec(events, path, compression=None)
        base = int(events.t[0]) if len(events) else 0
        with DsecEventsFile(path) as f:
            assert len(f) == len(events)
            got = f.read(base + a, base + a + d)
    assert got.equals(events.window(base + a, base + a + d))


def test_dsec_layout_on_disk(tmp_path, rng):

    ev = random_events(rng, 500, span_us=20_000).shifted(1_000_000)
    write(ev, tmp_path / "ev.h5")
    with h5py.File(tmp_path / "ev.h5") as f:
        assert f["events/t"].dtype == np.uint32 and f["events/p"].dtype == np.uint8
        assert f["events/x"].dtype == np.uint16 and f["events/y"].dtype == np.uint16
        assert int(f["t_offset"][()]) == ev.t[0]
        table = f["ms_to_idx"][()]
        t = f["events/t"][()].astype(np.int64)
        assert table.dtype == np.uint64 and table[0] == 0
        for ms, idx in enumerate(table):  # first index with t >= 1000 ms
            assert t[idx] >= 1000 * ms and (idx == 0 or t[idx - 1] < 1000 * ms)
        assert f["events"].attrs["height"] == 20 and f["events"].attrs["width"] == 30
        assert f["events/x"].compression is not None  # blosc through hdf5plugin


def test_ms_to_idx_known_values():
    t = np.array([0, 10, 999, 1000, 2500, 2999], dtype=np.int64)
    assert ms_to_idx(t).tolist() == [0, 3, 4]
    assert ms_to_idx(np.zeros(0, dtype=np.int64)).size == 0


@pytest.mark.parametrize("compression", ["blosc", "blosc:zstd", "gzip", None])
def test_dsec_compressions(tmp_path, events, compression):
    write_dsec(events, tmp_path / "c.h5", compression=compression)
    assert read(tmp_path / "c.h5").equals(events)


def test_dsec_times_beyond_uint32_are_an_error(tmp_path):
    ev = Events(x=[0, 1], y=[0, 0], t=[0, 2**32], p=[1, 1], height=2, width=2)
    with pytest.raises(EventsError, match="uint32"):
        write_dsec(ev, tmp_path / "big.h5")
    assert not (tmp_path / "big.h5").exists()
    with pytest.raises(EventsError, match="after the first event"):
        write_dsec(ev, tmp_path / "big.h5", t_offset_us=5)


def test_dsec_events_embed_in_a_group(tmp_path, events):
    path = tmp_path / "sequence.h5"
    with h5py.File(path, "w") as f:
        write_dsec_events(f.create_group("right"), events, t_offset_us=0)
    with h5py.File(path) as f, DsecEventsFile(f["right"]) as ef:
        assert ef.t_offset == 0
        assert ef.read().equals(events)
        assert ef.t_start_us == events.t[0] and ef.t_end_us == events.t[-1]


def test_dsec_without_size_attrs_defaults_to_480x640(tmp_path, events):
    path = tmp_path / "ev.h5"
    write_dsec(events, path)
    with h5py.File(path, "a") as f:
        del f["events"].attrs["height"], f["events"].attrs["width"]
    assert read(path).sensor_size == (480, 640)
    assert read(path, height=25, width=35).sensor_size == (25, 35)


def test_event_utils_microsecond_integers(tmp_path, events):
    path = tmp_path / "eu.h5"
    write(events, path, format="event_utils", time_unit="us")
    with h5py.File(path) as f:
        assert f["events/ts"].dtype == np.int64
    assert read(path).equals(events)


def test_event_utils_seconds_as_event_utils_writes(tmp_path, events):
    path = tmp_path / "eu.h5"
    with h5py.File(path, "w") as f:  # a file without any of our attributes
        f["events/xs"] = events.x.astype(np.int16)
        f["events/ys"] = events.y.astype(np.int16)
        f["events/ts"] = events.t / 1e6
        f["events/ps"] = (events.p > 0).astype(np.uint8)
    back = read(path, height=events.height, width=events.width)
    assert detect_format(path) == "event_utils" and back.equals(events)


def test_text_header_and_values(tmp_path):
    ev = Events(x=[3, 1], y=[2, 0], t=[1_500_000, 2_000_001], p=[1, -1], height=5, width=7)
    write(ev, tmp_path / "ev.txt")
    assert (tmp_path / "ev.txt").read_text().splitlines() == [
        "7 5",
        "1.500000 3 2 1",
        "2.000001 1 0 0",
    ]
    (tmp_path / "nohead.txt").write_text("0.000001 1 2 1\n0.5 0 0 0")
    back = read(tmp_path / "nohead.txt")
    assert back.t.tolist() == [1, 500_000] and back.sensor_size == (3, 2)


def test_text_reads_in_small_chunks(tmp_path, rng):

    ev = random_events(rng, 300)
    write(ev, tmp_path / "ev.txt")
    assert read(tmp_path / "ev.txt", chunk_bytes=64).equals(ev)
    assert read(tmp_path / "ev.txt", chunk_bytes=64, t_end_us=10_000).equals(ev.window(0, 10_000))
