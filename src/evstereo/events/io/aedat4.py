"""iniVation AEDAT4 files, decoded by a maintained package from PyPI.

Decoders (``decoder=`` option), tried in this order by ``"auto"``: ``aedat`` (MIT, Rust),
``dv_processing`` (Apache-2.0, iniVation's own C++ library), ``faery`` (LGPL-3.0), ``evlib``
(MIT). docs/formats.md compares them. The sensor size comes from the file's XML header
(``sizeX``/``sizeY`` of the first event stream).

A file cut short (a recording that was killed, a partial copy) is read up to its last whole
packet, with one :class:`~evstereo.errors.TruncatedFileWarning` giving the bytes left
undecoded; any other damage raises :class:`~evstereo.errors.FormatError`. The packet layout that
this check walks is in :mod:`evstereo.events.io.aedat4_layout`.
"""

from __future__ import annotations

import contextlib
import re
import struct
import tempfile
from collections.abc import Callable, Iterator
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
from ._guards import damage_as_format_error, times_us, warn_truncated
from .aedat4_layout import Aedat4Layout, read_layout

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
    if not match:
        return None
    return int(match.group(2)), int(match.group(1))


class _NoEventStream(Exception):
    """Raised by a decoder function for a file without an event stream."""


def _decode_aedat(path: Path) -> Arrays:
    aedat = import_optional("aedat", "aedat", FEATURE)
    decoder = aedat.Decoder(str(path))
    streams = [i for i, s in decoder.id_to_stream().items() if s.get("type") == "events"]
    if not streams:
        raise _NoEventStream
    chunks = [pk["events"] for pk in decoder if "events" in pk and pk["stream_id"] == streams[0]]
    return _join(chunks, "t", "on")


def _decode_dv_processing(path: Path) -> Arrays:
    dv = import_optional("dv_processing", "dv-processing", FEATURE)
    recording = dv.io.MonoCameraRecording(str(path))
    if not recording.isEventStreamAvailable():
        raise _NoEventStream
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


def _run(name: str, path: Path, shown: Path) -> Arrays:
    with damage_as_format_error(shown, f"the {name} decoder cannot read it as AEDAT4"):
        try:
            return DECODERS[name][1](path)
        except _NoEventStream:
            raise FormatError(f"{shown} holds no event stream") from None


def decode(path: Path, decoder: str, shown: Path | None = None) -> Arrays:
    """Raw arrays from one decoder (or the first installed one for ``"auto"``).

    Args:
        path: the file to decode.
        decoder: a name of :data:`DECODERS` or ``"auto"``.
        shown: the file to name in messages (default ``path``).

    Raises:
        FormatError: the decoder cannot read the file (its message follows the file's name).
        MissingDependencyError: the decoder (for ``"auto"``: every decoder) is not installed.
    """
    shown = path if shown is None else shown
    if decoder == "auto":
        for name in DECODERS:
            try:
                return _run(name, path, shown)
            except MissingDependencyError:
                continue
        raise MissingDependencyError("aedat", extra="formats", feature=FEATURE)
    if decoder not in DECODERS:
        raise FormatError(
            f"AEDAT4 decoder must be 'auto' or one of {list(DECODERS)}, got {decoder!r}"
        )
    return _run(decoder, path, shown)


def installed_decoder(decoder: str) -> str:
    """The decoder to use: ``decoder`` itself, or for ``"auto"`` the first installed one.

    Raises:
        FormatError: an unknown decoder name.
        MissingDependencyError: the decoder (for ``"auto"``: every decoder) is not installed.
    """
    if decoder != "auto" and decoder not in DECODERS:
        raise FormatError(
            f"AEDAT4 decoder must be 'auto' or one of {list(DECODERS)}, got {decoder!r}"
        )
    for name in DECODERS if decoder == "auto" else (decoder,):
        try:
            import_optional(name, DECODERS[name][0], FEATURE)
        except MissingDependencyError:
            if decoder != "auto":
                raise
            continue
        return name
    raise MissingDependencyError("aedat", extra="formats", feature=FEATURE)


@contextlib.contextmanager
def _whole_prefix(path: Path, layout: Aedat4Layout) -> Iterator[Path]:
    """A temporary copy of the whole packets of a truncated file, its header saying it has no
    data table (the table was cut off with the end)."""
    with tempfile.TemporaryDirectory(prefix="evstereo-aedat4-") as folder:
        copy = Path(folder) / path.name
        with open(path, "rb") as source, open(copy, "wb") as target:
            remaining = layout.whole_end
            while remaining > 0:
                block = source.read(min(remaining, 1 << 22))
                if not block:
                    break
                target.write(block)
                remaining -= len(block)
            if layout.table_field is not None:
                target.seek(layout.table_field)
                target.write(struct.pack("<q", -1))
        yield copy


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

    A truncated file gives the events of its whole packets and one
    :class:`~evstereo.errors.TruncatedFileWarning`.

    Raises:
        FormatError: the file is not AEDAT4, is cut inside its header, or is damaged.
        MissingDependencyError: no decoder (or not the requested one) is installed.
    """
    check_window(t_start_us, t_end_us)
    path = Path(path)
    if not path.is_file():
        raise FormatError(f"no such file: {path}")
    decoder = installed_decoder(decoder)
    layout = read_layout(path)
    if layout.truncated:
        with _whole_prefix(path, layout) as prefix:
            t, x, y, p = decode(prefix, decoder, shown=path)
        undecoded = layout.size - layout.whole_end
        where = "inside a packet" if undecoded else "before the data table its header announces"
        warn_truncated(path, undecoded, f"it ends {where}")
    else:
        t, x, y, p = decode(path, decoder)
    h, w = sensor_size(height, width, header_sensor_size(path), x, y)
    try:
        t = times_us(t, path)
        events = Events(x=x, y=y, t=t, p=(np.asarray(p) > 0).astype(np.uint8), height=h, width=w)
    except EventsError as exc:
        raise FormatError(f"{path} decoded to invalid events ({decoder}): {exc}") from exc
    return window(events, t_start_us, t_end_us)
