"""Property tests of every reader against damaged files: random truncations, bit flips and
header edits of the real sample recordings and of files the project's writers produce.

The property: reading either returns valid events or raises one of the project's errors
(:class:`~evstereo.errors.EvStereoError`); the only warnings are the project's own. Examples are
drawn from a fixed seed (``derandomize``), so a run is repeatable, and kept few to stay fast;
``EVSTEREO_FUZZ_EXAMPLES=500`` draws that many random examples per test instead.
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evstereo.errors import EvStereoError, EvStereoWarning
from evstereo.events import Events
from evstereo.events.io import read, write
from evstereo.testing import random_events

pytest.importorskip("aedat")
pytest.importorskip("faery")

REAL = {"aedat4": "sample.aedat4", "evt2": "evt2_sample.raw", "evt3": "evt3_sample.raw"}
WRITTEN = {
    "dsec": "ev.h5",
    "event_utils": "ev_utils.h5",
    "npy": "ev.npy",
    "npz": "ev.npz",
    "text": "ev.txt",
    "mvsec": "mvsec_data.hdf5",
}
LONG_RUN = os.environ.get("EVSTEREO_FUZZ_EXAMPLES")
FUZZ = settings(
    max_examples=int(LONG_RUN or 12),
    deadline=None,
    derandomize=not LONG_RUN,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _written_samples(folder: Path) -> dict[str, tuple[Path, str]]:
    events = random_events(np.random.default_rng(7), 60, 12, 16, span_us=5_000)
    samples = {}
    for fmt, name in WRITTEN.items():
        path = folder / name
        if fmt == "mvsec":
            rows = np.stack(
                [events.x, events.y, events.t / 1e6, events.p.astype(np.float64)], axis=1
            )
            with h5py.File(path, "w") as f:
                f["davis/left/events"] = rows
        else:
            write(events.shifted(1_000_000), path, format=fmt)
        samples[fmt] = (path, fmt)
    return samples


@pytest.fixture(scope="module")
def samples(tmp_path_factory) -> dict[str, tuple[Path, str]]:
    """Format name -> (sample file, format): the writers' outputs, and the real recordings
    when the shared data folder holds them."""
    from tests.conftest import SHARED_DATA

    found = _written_samples(tmp_path_factory.mktemp("written"))
    for fmt, name in REAL.items():
        path = SHARED_DATA / "real-events" / name
        if path.is_file():
            found[fmt] = (path, fmt)
    return found


def sample(samples, fmt: str) -> tuple[bytes, str, str]:
    if fmt not in samples:
        pytest.skip(f"the real {REAL[fmt]} is absent (shared data folder)")
    path, name = samples[fmt]
    return path.read_bytes(), path.suffix, name


def read_or_project_error(data: bytes, suffix: str, fmt: str) -> Events | None:
    """Read the bytes as a file, once by detection and once with the format named; fail the
    test when anything but a project error or warning comes out."""
    result = None
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"damaged{suffix}"
        path.write_bytes(data)
        for options in ({}, {"format": fmt}):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    result = read(path, **options)
                except EvStereoError as exc:
                    assert str(path) in str(exc) or "damaged" in str(exc) or path.name in str(exc)
            foreign = [w for w in caught if not issubclass(w.category, EvStereoWarning)]
            assert not foreign, [str(w.message) for w in foreign]
            if result is not None:
                assert result.t.dtype == np.int64 and len(result.x) == len(result.t)
                assert np.all(np.diff(result.t) >= 0)
    return result


ALL = sorted(set(REAL) | set(WRITTEN))


@pytest.mark.parametrize("fmt", ALL)
@FUZZ
@given(data=st.data())
def test_truncated_files_read_or_raise_project_errors(samples, fmt, data):
    raw, suffix, name = sample(samples, fmt)
    cut = data.draw(st.integers(0, len(raw) - 1), label="cut")
    read_or_project_error(raw[:cut], suffix, name)


@pytest.mark.parametrize("fmt", ALL)
@FUZZ
@given(data=st.data())
def test_bit_flips_read_or_raise_project_errors(samples, fmt, data):
    raw, suffix, name = sample(samples, fmt)
    damaged = bytearray(raw)
    region = data.draw(st.sampled_from([min(len(raw), 512), len(raw)]), label="region")
    for _ in range(data.draw(st.integers(1, 8), label="flips")):
        k = data.draw(st.integers(0, region - 1))
        damaged[k] ^= 1 << data.draw(st.integers(0, 7))
    read_or_project_error(bytes(damaged), suffix, name)


HEADER_VALUES = st.one_of(
    st.from_regex(r"\A-?[0-9]{1,12}\Z"),
    st.sampled_from(["", "abc", "nan", "inf", "1e300", "0", "-1", "0x10", "10x10", "65536"]),
    st.text(alphabet=st.characters(codec="latin-1", exclude_characters="\n"), max_size=12),
)


def _edit_text_header(raw: bytes, data) -> bytes:
    """Replace one ``%``-header line value (EVT) or the first line (text) with a drawn value."""
    lines = raw.split(b"\n")
    header = [i for i, line in enumerate(lines[:40]) if line.startswith(b"%")] or [0]
    k = data.draw(st.sampled_from(header), label="line")
    value = data.draw(HEADER_VALUES, label="value").encode("latin-1")
    line = lines[k]
    if line.startswith(b"% format") and b";" in line:
        parts = line.split(b";")
        j = data.draw(st.integers(1, len(parts) - 1))
        key = parts[j].split(b"=")[0]
        parts[j] = key + b"=" + value
        lines[k] = b";".join(parts)
    elif line.startswith(b"%"):
        lines[k] = b" ".join(line.split(b" ")[:2]) + b" " + value
    else:
        lines[k] = value + b" " + data.draw(HEADER_VALUES).encode("latin-1")
    return b"\n".join(lines)


def _edit_binary_header(raw: bytes, data) -> bytes:
    """Overwrite a few bytes of the first 4 KiB (magic, sizes, HDF5 superblock, npy dict)."""
    start = data.draw(st.integers(0, min(len(raw), 4096) - 1), label="at")
    patch = data.draw(st.binary(min_size=1, max_size=16), label="bytes")
    return raw[:start] + patch + raw[start + len(patch) :]


@pytest.mark.parametrize("fmt", ALL)
@FUZZ
@given(data=st.data())
def test_header_edits_read_or_raise_project_errors(samples, fmt, data):
    raw, suffix, name = sample(samples, fmt)
    if fmt in ("evt2", "evt3", "text"):
        edited = _edit_text_header(raw, data)
    else:
        edited = _edit_binary_header(raw, data)
    read_or_project_error(edited, suffix, name)


@pytest.mark.parametrize("fmt", ["aedat4", "evt2", "evt3"])
@FUZZ
@given(data=st.data())
def test_truncated_streams_keep_a_prefix_of_the_whole_file(samples, fmt, data):
    """A cut after the header gives the first events of the whole file, never other ones."""
    raw, suffix, name = sample(samples, fmt)
    whole = read(samples[fmt][0])
    cut = data.draw(st.integers(len(raw) // 20, len(raw) - 1), label="cut")
    events = read_or_project_error(raw[:cut], suffix, name)
    if events is not None and len(events):
        assert len(events) <= len(whole)
        m = max(len(events) - 64, 0)  # a cut inside a vector word may change the last events
        np.testing.assert_array_equal(events.x[:m], whole.x[:m])
        np.testing.assert_array_equal(events.t[:m], whole.t[:m])
