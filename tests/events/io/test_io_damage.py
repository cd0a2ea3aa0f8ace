"""Damaged event files, one named test per case found by fuzzing: each raises a project error
naming the file and what is wrong, or (a truncated stream) reads what is whole and warns once."""

from __future__ import annotations

import warnings

import h5py
import numpy as np
import pytest

from evstereo.errors import ConfigError, FormatError, TruncatedFileWarning
from evstereo.events import Events
from evstereo.events.io import read, write
from evstereo.events.io.aedat4_layout import read_layout

pytest.importorskip("aedat")
pytest.importorskip("faery")


def real(shared_data, name: str) -> bytes:
    path = shared_data / "real-events" / name
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    return path.read_bytes()


def header_end(raw: bytes) -> int:
    """Bytes of the ``%`` header lines of a Prophesee ``.raw``."""
    end = 0
    while raw[end : end + 1] == b"%":
        end = raw.index(b"\n", end) + 1
    return end


def read_warnings(path, **options) -> tuple[Events, list[warnings.WarningMessage]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        events = read(path, **options)
    return events, [w for w in caught if issubclass(w.category, TruncatedFileWarning)]


# --- AEDAT4 ------------------------------------------------------------------------------


def test_aedat4_empty_file(tmp_path):
    path = tmp_path / "empty.aedat4"
    path.write_bytes(b"")
    with pytest.raises(FormatError, match=r"empty\.aedat4 is not an AEDAT4 file.*it is empty"):
        read(path)


def test_aedat4_garbage(tmp_path):
    path = tmp_path / "garbage.aedat4"
    path.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(FormatError, match=r"garbage\.aedat4 is not an AEDAT4 file"):
        read(path)


def test_aedat4_header_then_garbage(tmp_path, shared_data):
    raw = real(shared_data, "sample.aedat4")
    path = tmp_path / "hdr.aedat4"
    path.write_bytes(raw[:2000] + bytes(3000))
    with pytest.raises(FormatError, match=r"hdr\.aedat4: the aedat decoder cannot read it"):
        read(path)


def test_aedat4_truncated_inside_header(tmp_path, shared_data):
    path = tmp_path / "cut.aedat4"
    path.write_bytes(real(shared_data, "sample.aedat4")[:300])
    with pytest.raises(FormatError, match=r"cut\.aedat4 is truncated or damaged inside its"):
        read(path)


def test_aedat4_truncated_to_half_reads_whole_packets_and_warns_once(tmp_path, shared_data):
    raw = real(shared_data, "sample.aedat4")
    whole = read(shared_data / "real-events" / "sample.aedat4")
    path = tmp_path / "half.aedat4"
    path.write_bytes(raw[: len(raw) // 2])
    events, caught = read_warnings(path)
    layout = read_layout(path)
    assert len(caught) == 1
    assert caught[0].message.undecoded_bytes == len(raw) // 2 - layout.whole_end > 0
    assert f"{caught[0].message.undecoded_bytes} byte(s)" in str(caught[0].message)
    assert "half.aedat4 is truncated" in str(caught[0].message)
    assert 0 < len(events) < len(whole)
    np.testing.assert_array_equal(events.t, whole.t[: len(events)])
    np.testing.assert_array_equal(events.x, whole.x[: len(events)])


def test_aedat4_whole_file_gives_no_warning(shared_data):
    real(shared_data, "sample.aedat4")
    events, caught = read_warnings(shared_data / "real-events" / "sample.aedat4")
    assert caught == [] and len(events) == 111_954


# --- Prophesee EVT2 / EVT3 ---------------------------------------------------------------


@pytest.mark.parametrize("name", ["evt2_sample.raw", "evt3_sample.raw"])
def test_evt_header_then_garbage(tmp_path, shared_data, name):
    raw = real(shared_data, name)
    path = tmp_path / name
    garbage = np.random.default_rng(0).bytes(4000)
    path.write_bytes(raw[: header_end(raw)] + garbage)
    with pytest.raises(FormatError, match=rf"{name}: the faery decoder cannot read it .*overflow"):
        read(path)


@pytest.mark.parametrize(("name", "version"), [("evt2_sample.raw", "2"), ("evt3_sample.raw", "3")])
def test_evt_geometry_smaller_than_the_events(tmp_path, shared_data, name, version):
    raw = real(shared_data, name)
    path = tmp_path / name
    path.write_bytes(
        f"% evt {version}.0\n% geometry 10x10\n% end\n".encode() + raw[header_end(raw) :]
    )
    with pytest.raises(FormatError, match="overflow.*an event lies outside the sensor"):
        read(path)


def test_evt3_format_height_not_a_number(tmp_path):
    path = tmp_path / "bad.raw"
    path.write_bytes(b"% format EVT3;height=abc;width=10\n% end\n" + bytes(64))
    with pytest.raises(FormatError, match=r"bad\.raw: the header's height='abc' is not a whole"):
        read(path)


@pytest.mark.parametrize(("name", "word"), [("evt2_sample.raw", 4), ("evt3_sample.raw", 2)])
def test_evt_truncated_inside_a_word_reads_the_rest_and_warns_once(
    tmp_path, shared_data, name, word
):
    raw = real(shared_data, name)
    start = header_end(raw)
    cut = start + (len(raw) - start) // 2 // word * word + word - 1  # mid-stream, mid-word
    path = tmp_path / name
    path.write_bytes(raw[:cut])
    events, caught = read_warnings(path)
    whole = read(shared_data / "real-events" / name)
    assert len(caught) == 1 and caught[0].message.undecoded_bytes == word - 1
    assert f"{word - 1} byte(s) at its end left undecoded" in str(caught[0].message)
    assert 0 < len(events) < len(whole)


# --- HDF5 layouts, NumPy, text -----------------------------------------------------------


def dsec_file(path, t_offset) -> None:
    with h5py.File(path, "w") as f:
        f["events/x"] = np.zeros(2, np.uint16)
        f["events/y"] = np.zeros(2, np.uint16)
        f["events/t"] = np.array([1, 2], np.uint32)
        f["events/p"] = np.ones(2, np.uint8)
        f["t_offset"] = t_offset
        f["ms_to_idx"] = np.zeros(1, np.uint64)


@pytest.mark.parametrize(
    ("t_offset", "what"),
    [(np.zeros(0, np.int64), "got 0 values"), ("abc", "got dtype"), (np.nan, "whole number")],
)
def test_dsec_t_offset_empty_string_or_nan(tmp_path, t_offset, what):
    path = tmp_path / "ev.h5"
    dsec_file(path, t_offset)
    with pytest.raises(FormatError, match=rf"ev\.h5: t_offset must be .*{what}"):
        read(path)


def test_npz_with_a_vector_height(tmp_path):
    ev = Events(x=[1], y=[1], t=[5], p=[1], height=4, width=4)
    path = tmp_path / "vec.npz"
    np.savez(path, events=ev.to_structured(), height=np.array([4, 4]), width=np.int64(4))
    with pytest.raises(FormatError, match=r"vec\.npz: 'height' must be one integer"):
        read(path)


def test_event_utils_with_string_times(tmp_path):
    path = tmp_path / "eu.h5"
    with h5py.File(path, "w") as f:
        f["events/xs"] = np.zeros(2, np.int16)
        f["events/ys"] = np.zeros(2, np.int16)
        f["events/ts"] = np.array([b"a", b"b"])
        f["events/ps"] = np.ones(2, np.uint8)
    with pytest.raises(FormatError, match=r"eu\.h5: the times \(events/ts\) must be numbers"):
        read(path)


def test_empty_npy(tmp_path):
    path = tmp_path / "empty.npy"
    path.write_bytes(b"")
    with pytest.raises(FormatError, match=r"empty\.npy is empty"):
        read(path)


def test_truncated_npy(tmp_path, events):
    path = tmp_path / "ev.npy"
    write(events, path)
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(FormatError, match=r"ev\.npy is not a readable \.npy file"):
        read(path)


@pytest.mark.parametrize(
    ("time", "what"),
    [
        ("nan", "not finite"),
        ("inf", "not finite"),
        ("-inf", "not finite"),
        ("1e300", "out of range"),
    ],
)
def test_text_time_not_finite_or_out_of_range(tmp_path, time, what):
    path = tmp_path / "ev.txt"
    path.write_text(f"0.1 1 2 1\n{time} 1 2 1\n")
    with pytest.raises(FormatError, match=rf"ev\.txt: time t\[1\] = .* is {what}"):
        read(path)


def test_npy_float_times_out_of_range(tmp_path):
    array = np.zeros(2, dtype=[("x", "u2"), ("y", "u2"), ("t", "f8"), ("p", "i1")])
    array["t"] = [0.0, 1e300]
    array["p"] = 1
    np.save(tmp_path / "ev.npy", array)
    with pytest.raises(FormatError, match="out of range"):
        read(tmp_path / "ev.npy", height=4, width=4)


def test_npy_uint64_times_past_int64(tmp_path):
    array = np.zeros(2, dtype=[("x", "u2"), ("y", "u2"), ("t", "u8"), ("p", "i1")])
    array["t"] = [0, 2**63 + 5]
    array["p"] = 1
    np.save(tmp_path / "ev.npy", array)
    with pytest.raises(FormatError, match="does not fit int64"):
        read(tmp_path / "ev.npy", height=4, width=4)


def test_mvsec_nan_time_is_refused(tmp_path):
    path = tmp_path / "mvsec_data.hdf5"
    with h5py.File(path, "w") as f:
        f["davis/left/events"] = np.array([[1, 1, 0.5, 1], [1, 1, np.nan, -1]])
    with pytest.raises(FormatError, match=r"mvsec_data\.hdf5: time .* is not finite"):
        read(path)


def test_unknown_reader_option():
    with pytest.raises(ConfigError, match="the text reader has no option 'bogus'; its options: "):
        read("whatever.txt", format="text", bogus="1")


def test_reader_option_of_the_wrong_type(tmp_path):
    (tmp_path / "ev.txt").write_text("0.1 1 2 1\n")
    with pytest.raises(ConfigError, match="chunk_bytes takes a whole number, got 'abc'"):
        read(tmp_path / "ev.txt", chunk_bytes="abc")
    assert len(read(tmp_path / "ev.txt", chunk_bytes="7")) == 1
    with pytest.raises(ConfigError, match="chunk_bytes must be at least 1"):
        read(tmp_path / "ev.txt", chunk_bytes=0)


def test_aedat4_description_not_utf8_is_refused_before_the_decoder(tmp_path, shared_data):
    """The aedat package aborts the interpreter (a Rust panic in a destructor) on such a
    header, so the reader must refuse it itself."""
    raw = bytearray(real(shared_data, "sample.aedat4"))
    at = raw.index(b"<dv version") + 200
    raw[at : at + 2] = b"\xec\x91"  # a UTF-8 lead byte without its continuation
    path = tmp_path / "bad_utf8.aedat4"
    path.write_bytes(bytes(raw))
    with pytest.raises(FormatError, match=r"bad_utf8\.aedat4: its AEDAT4 IOHeader is damaged"):
        read_layout(path)
    with pytest.raises(FormatError, match="IOHeader is damaged"):
        read(path)


def test_dsec_file_with_nan_times_refuses_its_span(tmp_path):
    from evstereo.events.io import DsecEventsFile

    path = tmp_path / "ev.h5"
    dsec_file(path, np.int64(0))
    with h5py.File(path, "r+") as f:
        del f["events/t"]
        f["events/t"] = np.array([1.0, np.nan])
    with DsecEventsFile(path) as events_file:
        assert events_file.t_start_us == 1
        with pytest.raises(FormatError, match=r"ev\.h5: time events/t\[0\] = nan is not finite"):
            _ = events_file.t_end_us


def test_event_utils_nan_time_is_refused(tmp_path):
    path = tmp_path / "eu.h5"
    with h5py.File(path, "w") as f:
        f["events/xs"] = np.zeros(2, np.int16)
        f["events/ys"] = np.zeros(2, np.int16)
        f["events/ts"] = np.array([0.5, np.nan])
        f["events/ps"] = np.ones(2, np.uint8)
    with pytest.raises(FormatError, match=r"eu\.h5: time events/ts\[1\] = nan is not finite"):
        read(path)


def test_hdf5_key_that_is_a_group_not_a_dataset(tmp_path):
    path = tmp_path / "mvsec_data.hdf5"
    with h5py.File(path, "w") as f:
        f.create_group("davis/left/events")
    with pytest.raises(FormatError, match="davis/left/events of the MVSEC .* must be a dataset"):
        read(path, format="mvsec")
