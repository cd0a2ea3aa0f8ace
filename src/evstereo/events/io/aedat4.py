"""iniVation AEDAT4 files, decoded by a maintained package from PyPI.

Decoders (``decoder=`` option), tried in this order by ``"auto"``: ``aedat`` (MIT, Rust),
``dv_processing`` (Apache-2.0, iniVation's own C++ library), ``faery`` (LGPL-3.0), ``evlib``
(MIT). docs/formats.md compares them. The sensor size comes from the file's XML header
(``sizeX``/``sizeY`` of the first event stream).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from evstereo.errors import EventsError, FormatError, MissingDependencyError

from ..container import Events
from ._common import (
    AEDAT4_MAGIC,
    PathLike,
    Probe,
    check_window,
    import_optional,
    sensor_size,
    window,
)

FEATURE = "reading AEDAT4 files"
Arrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # t (us), x, y, p (0/1 or ±1)


def sniff(probe: Probe) -> bool:
    return probe.head.startswith(AEDAT4_MAGIC)


def header_sensor_size(path: PathLike) -> tuple[int, int] | None:
    """``(height, width)`` of the first event stream named in the AEDAT4 XML header, or None."""
    with open(path, "rb") as fh:
        head = fh.read(1 << 16).decode("latin-1")
    match = re.search(
        r'typeIdentifier"[^>]*>EVTS<.*?sizeX"[^>]*>(\d+)<.*?sizeY"[^>]*>(\d+)<', head, re.S
    )
    return (int(match.group(2)), int(match.group(1))) if match else None


def _decode_aedat(path: Path) -> Arrays:
    aedat = import_optional("aedat", "aedat", FEATURE)
    decoder = aedat.Decoder(str(path))
    streams = [i for i, s in decoder.id_to_stream().items() if s.get("type") == "events"]
    if not streams:
        raise FormatError(f"{path} holds no event stream")
    chunks = [pk["events"] for pk in decoder if "events" in pk and pk["stream_id"] == streams[0]]
    return _join(chunks, "t", "on")


def _decode_dv_processing(path: Path) -> Arrays:
    dv = import_optional("dv_processing", "dv-processing", FEATURE)
    recording = dv.io.MonoCameraRecording(str(path))
    if not recording.isEventStreamAvailable():
        raise FormatError(f"{path} holds no event stream")
    chunks = []
    while recording.isRunning():
        batch = recording.getNextEventBatch()
        if batch is None:
            break
        chunks.append(batch.numpy())
    return _join(chunks, "timestamp", "polarity")


def _decode_faery(path: Path) -> Arrays:
    faery = import_optional("faery", "faery", FEATURE)
    return _join(list(faery.events_stream_from_file(path)), "t", "on")


def _decode_evlib(path: Path) -> Arrays:
    evlib = import_optional("evlib", "evlib", FEATURE)
    frame = evlib.load_events(str(path)).collect()
    t = frame["t"].to_numpy().astype("timedelta64[us]").astype(np.int64)
    return t, frame["x"].to_numpy(), frame["y"].to_numpy(), frame["polarity"].to_numpy()


def _join(chunks: list[np.ndarray], t_name: str, p_name: str) -> Arrays:
    if not chunks:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty, empty
    a = np.concatenate(chunks)
    return a[t_name].astype(np.int64), a["x"], a["y"], a[p_name].astype(np.int8)


DECODERS: dict[str, tuple[str, Callable[[Path], Arrays]]] = {
    "aedat": ("aedat", _decode_aedat),
    "dv_processing": ("dv-processing", _decode_dv_processing),
    "faery": ("faery", _decode_faery),
    "evlib": ("evlib", _decode_evlib),
}
"""Decoder name -> (PyPI package, function path -> (t us, x, y, p)), in ``auto`` order."""


def decode(path: Path, decoder: str) -> Arrays:
    """Raw arrays from one decoder (or the first installed one for ``"auto"``)."""
    if decoder == "auto":
        for _name, (_, fn) in DECODERS.items():
            try:
                return fn(path)
            except MissingDependencyError:
                continue
        raise MissingDependencyError("aedat", extra="formats", feature=FEATURE)
    if decoder not in DECODERS:
        raise FormatError(
            f"AEDAT4 decoder must be 'auto' or one of {list(DECODERS)}, got {decoder!r}"
        )
    return DECODERS[decoder][1](path)


def read_aedat4(
    path: PathLike,
    *,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
    decoder: str = "auto",
) -> Events:
    """Read the (first) event stream of an AEDAT4 file; times are the file's absolute
    microseconds.

    Raises:
        MissingDependencyError: no decoder (or not the requested one) is installed.
    """
    check_window(t_start_us, t_end_us)
    path = Path(path)
    t, x, y, p = decode(path, decoder)
    h, w = sensor_size(height, width, header_sensor_size(path), x, y)
    try:
        events = Events(x=x, y=y, t=t, p=(np.asarray(p) > 0).astype(np.uint8), height=h, width=w)
    except EventsError as exc:
        raise FormatError(f"{path} decoded to invalid events ({decoder}): {exc}") from exc
    return window(events, t_start_us, t_end_us)
