"""Readers on real sensor recordings from ../shared/data/real-events (skipped when absent)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from evstereo.events.io import detect_format, read
from evstereo.events.io import prophesee as prophesee_module


def _has(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


AEDAT4_DECODERS = [
    pytest.param(
        d,
        marks=[pytest.mark.skipif(not _has(m), reason=f"{m} not installed")]
        + ([pytest.mark.slow] if d == "evlib" else []),
    )
    for d, m in [
        ("aedat", "aedat"),
        ("dv_processing", "dv_processing"),
        ("faery", "faery"),
        ("evlib", "evlib"),
    ]
]
EVT_DECODERS = [
    pytest.param(d, marks=pytest.mark.skipif(not _has(d), reason=f"{d} not installed"))
    for d in ("faery", "evlib", "expelliarmus")
]
# evlib's import loads torch and its models (over ten seconds): keep it out of the fast suite.
EVT_DECODERS_FAST = [p for p in EVT_DECODERS if p.values[0] != "evlib"]


def _evt3_spec_times(path) -> np.ndarray:
    """Timestamps of every event of an EVT3 file, decoded from the encoding's definition:
    TIME_HIGH (type 0x8) sets bits 23..12, TIME_LOW (0x6) sets bits 11..0; each ADDR_X (0x2)
    is one event, each VECT_12 (0x4) / VECT_8 (0x5) one event per set mask bit."""
    raw = path.read_bytes()
    words = np.frombuffer(raw[prophesee_module_header_length(raw) :], dtype="<u2")
    kind, value = words >> 12, (words & 0xFFF).astype(np.int64)

    def held(mask):  # value of the latest word of that kind, at each word
        idx = np.where(mask, np.arange(len(words)), -1)
        idx = np.maximum.accumulate(idx)
        return np.where(idx >= 0, value[np.maximum(idx, 0)], 0)

    t = (held(kind == 0x8) << 12) | held(kind == 0x6)
    count = np.zeros(len(words), dtype=np.int64)
    count[kind == 0x2] = 1
    count[kind == 0x4] = _popcount(value[kind == 0x4])
    count[kind == 0x5] = _popcount(value[kind == 0x5] & 0xFF)
    return np.repeat(t, count)


def _popcount(values: np.ndarray) -> np.ndarray:
    as_bytes = values.astype(">u2").view(np.uint8).reshape(-1, 2)
    return np.unpackbits(as_bytes, axis=1).sum(axis=1).astype(np.int64)


def prophesee_module_header_length(raw: bytes) -> int:
    pos = 0
    while raw[pos : pos + 1] == b"%":
        pos = raw.index(b"\n", pos) + 1
    return pos


@pytest.mark.parametrize("decoder", AEDAT4_DECODERS)
def test_aedat4_sample(shared_data, decoder):
    path = shared_data / "real-events" / "sample.aedat4"
    assert detect_format(path) == "aedat4"
    ev = read(path, decoder=decoder)
    assert len(ev) == 111_954
    assert ev.sensor_size == (240, 320)  # DVXplorer, from the XML header
    assert np.all(np.diff(ev.t) >= 0)
    assert 0.58 < ev.duration_us / 1e6 < 0.60
    assert set(np.unique(ev.p).tolist()) == {-1, 1}


def test_aedat4_decoders_agree(shared_data):
    available = [d for d in ("aedat", "dv_processing", "faery") if _has(d)]
    if len(available) < 2:
        pytest.skip("fewer than two AEDAT4 decoders installed")
    path = shared_data / "real-events" / "sample.aedat4"
    first = read(path, decoder=available[0])
    for name in available[1:]:
        assert read(path, decoder=name).equals(first), name


@pytest.mark.parametrize("decoder", EVT_DECODERS_FAST)
def test_evt3_sample_matches_reference(shared_data, decoder):
    folder = shared_data / "real-events"
    assert detect_format(folder / "evt3_sample.raw") == "evt3"
    ev = read(folder / "evt3_sample.raw", decoder=decoder)
    ref = np.load(folder / "evt3_sample.npy")
    assert len(ev) == len(ref) == 219_596
    assert ev.sensor_size == (720, 1280)  # Gen4.1, named by the header's plugin
    np.testing.assert_array_equal(ev.x, ref["x"])
    np.testing.assert_array_equal(ev.y, ref["y"])
    np.testing.assert_array_equal(ev.p, np.where(ref["p"] > 0, 1, -1))
    assert np.all(np.diff(ev.t) >= 0)
    spec = _evt3_spec_times(folder / "evt3_sample.raw")
    if decoder == "expelliarmus":
        # the reference .npy is expelliarmus' decode: equal field by field
        np.testing.assert_array_equal(ev.t, ref["t"])
    else:
        # faery keeps the larger of two decreasing TIME_LOW words: within 11 us of the spec
        assert np.max(np.abs(ev.t - spec)) <= 11
        assert np.count_nonzero(ev.t != spec) < 0.01 * len(ev)


@pytest.mark.slow
def test_evt3_evlib_follows_the_encoding(shared_data):
    pytest.importorskip("evlib")
    path = shared_data / "real-events" / "evt3_sample.raw"
    np.testing.assert_array_equal(read(path, decoder="evlib").t, _evt3_spec_times(path))


def test_evt3_spec_decode_helper_counts_every_event(shared_data):
    spec = _evt3_spec_times(shared_data / "real-events" / "evt3_sample.raw")
    assert len(spec) == 219_596 and spec[0] == 11_718_656 and np.all(np.diff(spec) >= 0)


@pytest.mark.parametrize("decoder", EVT_DECODERS_FAST)
def test_evt2_sample(shared_data, decoder):
    path = shared_data / "real-events" / "evt2_sample.raw"
    assert detect_format(path) == "evt2"
    ev = read(path, decoder=decoder)
    assert 538_000 < len(ev) < 540_000
    assert ev.sensor_size == (480, 640)  # Gen3, named by the header's plugin
    assert np.all(np.diff(ev.t) >= 0)
    assert 49_000 <= ev.duration_us <= 51_000
    assert ev.x.max() < 640 and ev.y.max() < 480


def test_evt2_window(shared_data):
    path = shared_data / "real-events" / "evt2_sample.raw"
    whole = read(path)
    t0 = whole.t_start_us + 10_000
    part = read(path, t_start_us=t0, t_end_us=t0 + 5_000)
    assert part.equals(whole.window(t0, t0 + 5_000)) and 0 < len(part) < len(whole)


def test_reference_npy_reads_as_npy(shared_data):
    path = shared_data / "real-events" / "evt3_sample.npy"
    assert detect_format(path) == "npy"
    ev = read(path, height=720, width=1280)
    assert len(ev) == 219_596 and ev.sensor_size == (720, 1280)


def test_header_sensor_sizes():
    assert prophesee_module.header_sensor_size({"format": "EVT3;height=720;width=1280"}) == (
        720,
        1280,
    )
    assert prophesee_module.header_sensor_size({"geometry": "640x480"}) == (480, 640)
    assert prophesee_module.header_sensor_size({"plugin_name": "hal_plugin_imx636_evk4"}) == (
        720,
        1280,
    )
    assert prophesee_module.header_sensor_size({"plugin_name": "unknown"}) is None
    assert prophesee_module.encoding({"format": "EVT2;height=480;width=640"}) == "evt2"
    assert prophesee_module.encoding({"evt": "3.0"}) == "evt3"
