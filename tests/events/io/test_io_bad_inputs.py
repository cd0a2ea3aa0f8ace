"""Bad inputs each raise the documented exception with a message naming the problem."""

from __future__ import annotations

import sys

import h5py
import numpy as np
import pytest

from evstereo.errors import (
    EventsError,
    FormatError,
    MissingDependencyError,
    UnknownFormatError,
)
from evstereo.events.io import detect_format, read, write


def test_truncated_hdf5(tmp_path, events):
    path = tmp_path / "ev.h5"
    write(events, path)
    data = path.read_bytes()
    (tmp_path / "cut.h5").write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match="truncated or damaged"):
        read(tmp_path / "cut.h5")


def test_hdf5_with_missing_keys(tmp_path):
    path = tmp_path / "wrong.h5"
    with h5py.File(path, "w") as f:
        f["events/x"] = np.zeros(3, dtype=np.uint16)
        f["events/t"] = np.zeros(3, dtype=np.uint32)
    assert detect_format(path) == "dsec"  # a .h5 with no known layout goes to the DSEC reader
    with pytest.raises(FormatError, match=r"not in the DSEC events layout: missing \['events/y'"):
        read(path)


def test_event_utils_with_missing_keys(tmp_path):
    path = tmp_path / "wrong.h5"
    with h5py.File(path, "w") as f:
        f["events/xs"] = np.zeros(3)
        f["events/ts"] = np.zeros(3)
    with pytest.raises(FormatError, match=r"missing \['events/ys', 'events/ps'\]"):
        read(path)


def test_text_that_is_not_events(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("0.1 1 2 1\n0.2 3 4 0\nhello world, not an event\n")
    with pytest.raises(FormatError, match="line 3: expected an event 't x y p'"):
        read(path)
    (tmp_path / "three.txt").write_text("640 480\n0.1 1 2\n")
    with pytest.raises(FormatError, match="line 2"):
        read(tmp_path / "three.txt")


def test_text_with_bad_polarity(tmp_path):
    (tmp_path / "p.txt").write_text("0.1 1 2 5\n")
    with pytest.raises(EventsError, match="polarity"):
        read(tmp_path / "p.txt")


def test_unsorted_times(tmp_path):
    (tmp_path / "unsorted.txt").write_text("0.2 1 2 1\n0.1 3 4 0\n")
    with pytest.raises(EventsError, match="sorted"):
        read(tmp_path / "unsorted.txt")
    array = np.zeros(2, dtype=[("x", "u2"), ("y", "u2"), ("t", "i8"), ("p", "i1")])
    array["t"] = [5, 1]
    array["p"] = 1
    np.save(tmp_path / "unsorted.npy", array)
    with pytest.raises(EventsError, match="sorted"):
        read(tmp_path / "unsorted.npy")


def test_unknown_format(tmp_path):
    path = tmp_path / "mystery.bin"
    path.write_bytes(b"\x00\x01\x02 nothing known")
    with pytest.raises(UnknownFormatError, match="known formats: dsec, event_utils, mvsec"):
        read(path)
    with pytest.raises(UnknownFormatError, match="known formats"):
        read(path, format="nope")
    with pytest.raises(UnknownFormatError, match="writable formats"):
        write(read_any_events(), tmp_path / "out.bin")
    with pytest.raises(UnknownFormatError, match="read-only"):
        write(read_any_events(), tmp_path / "out.h5", format="mvsec")


def test_raw_without_header_is_ambiguous(tmp_path):
    (tmp_path / "x.raw").write_bytes(b"\x00" * 64)
    with pytest.raises(UnknownFormatError, match="fits several"):
        detect_format(tmp_path / "x.raw")


def test_missing_file():
    with pytest.raises(FormatError, match="no such file"):
        read("/nonexistent/events.h5")


def read_any_events():
    from evstereo.events import Events

    return Events(x=[0], y=[0], t=[0], p=[1], height=1, width=1)


@pytest.mark.parametrize(
    ("fmt", "decoder", "module", "header"),
    [
        ("aedat4", "aedat", "aedat", b"#!AER-DAT4.0\r\n"),
        ("evt3", "faery", "faery", b"% evt 3.0\n% geometry 640x480\n"),
        ("evt3", "expelliarmus", "expelliarmus", b"% evt 3.0\n% geometry 640x480\n"),
    ],
)
def test_missing_decoder(tmp_path, monkeypatch, fmt, decoder, module, header):
    path = tmp_path / f"rec.{'aedat4' if fmt == 'aedat4' else 'raw'}"
    path.write_bytes(header + b"\x00" * 32)
    monkeypatch.setitem(sys.modules, module, None)  # import now raises ImportError
    with pytest.raises(
        MissingDependencyError, match=rf"needs the optional package '{module}'"
    ) as info:
        read(path, decoder=decoder)
    assert info.value.extra == "formats" and "evstereo[formats]" in str(info.value)


def test_no_decoder_at_all(tmp_path, monkeypatch):
    path = tmp_path / "rec.raw"
    path.write_bytes(b"% evt 3.0\n% geometry 640x480\n" + b"\x00" * 32)
    for module in ("faery", "evlib", "expelliarmus"):
        monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(MissingDependencyError, match="reading Prophesee EVT3 files"):
        read(path)


def test_unknown_decoder_name(tmp_path):
    path = tmp_path / "rec.raw"
    path.write_bytes(b"% evt 2.0\n% geometry 640x480\n")
    with pytest.raises(FormatError, match="decoder must be 'auto' or one of"):
        read(path, decoder="nope")


def test_window_end_before_start(tmp_path, events):
    write(events, tmp_path / "ev.h5")
    with pytest.raises(EventsError, match="before its start"):
        read(tmp_path / "ev.h5", t_start_us=10, t_end_us=5)
