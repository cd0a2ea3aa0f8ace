"""The DSEC event layout in HDF5.

Layout (DSEC ``events.h5``): datasets ``events/x``, ``events/y`` (uint16), ``events/t``
(uint32 microseconds relative to ``t_offset``), ``events/p`` (uint8 0/1); ``t_offset`` (int64
microseconds, a scalar dataset: absolute time = ``t + t_offset``); ``ms_to_idx`` (uint64, entry
``ms`` is the first index with ``t >= 1000 * ms``, so ``ms_to_idx[0] = 0``). DSEC stores no
sensor size (its event cameras are 480x640); evstereo's writer adds ``height`` and ``width``
attributes to the ``events`` group, which the reader prefers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from evstereo.errors import EventsError, FormatError
from evstereo.fileio import atomic_path

from ..container import Events
from ._common import PathLike, Probe, check_window, import_h5py, open_hdf5, require_keys
from ._guards import (
    INT64_MAX,
    INT64_MIN,
    MAX_ABS_TIME_US,
    damage_as_format_error,
    times_us,
)

DSEC_KEYS = ("events/x", "events/y", "events/t", "events/p", "t_offset", "ms_to_idx")
DSEC_HEIGHT, DSEC_WIDTH = 480, 640
UINT32_MAX = int(np.iinfo(np.uint32).max)
CHUNK_EVENTS = 1 << 16
COMPRESSIONS = ("blosc", "blosc:lz4", "blosc:zstd", "gzip", None)


def sniff(probe: Probe) -> bool:
    return probe.hdf5_has("events/x", "events/t", "ms_to_idx")


class DsecEventsFile:
    """Random access to the events of a DSEC-layout file (or group) by time window.

    Only the ``ms_to_idx`` table and the requested slice are read: a window costs one read of
    the times between the window's millisecond bounds, then a binary search inside that chunk.

    Args:
        source: a file path, or an open h5py File/Group holding the layout (left open on exit).
        height, width: sensor size; default the file's ``height``/``width`` attributes, else
            DSEC's 480x640.

    Raises:
        FormatError: the file cannot be opened or misses keys of the layout.

    Examples:
        >>> with DsecEventsFile("events.h5") as f:  # doctest: +SKIP
        ...     ev = f.read(f.t_start_us, f.t_start_us + 50_000)
    """

    def __init__(
        self, source: PathLike | Any, *, height: int | None = None, width: int | None = None
    ) -> None:
        h5py = import_h5py()
        if isinstance(source, h5py.Group):
            self._file, self._owns = source, False
            where = f"HDF5 group {source.name!r} of {source.file.filename}"
        else:
            self._file, self._owns = open_hdf5(source), True
            where = str(source)
        try:
            require_keys(self._file, DSEC_KEYS, "DSEC events", where)
            group = self._file["events"]
            self._x, self._y, self._t, self._p = (group[k] for k in ("x", "y", "t", "p"))
            lengths = {len(d) for d in (self._x, self._y, self._t, self._p)}
            if len(lengths) != 1:
                raise FormatError(f"{where}: events/x, y, t, p have different lengths {lengths}")
            with damage_as_format_error(where, "cannot read the DSEC layout"):
                self.t_offset = _t_offset(self._file["t_offset"], where)
                self._ms_to_idx = _ms_to_idx_table(self._file["ms_to_idx"], where)
                stored_h = group.attrs.get("height", self._file.attrs.get("height"))
                stored_w = group.attrs.get("width", self._file.attrs.get("width"))
            self.height = _size(height, stored_h, DSEC_HEIGHT, "height", where)
            self.width = _size(width, stored_w, DSEC_WIDTH, "width", where)
        except BaseException:
            self.close()
            raise
        self._where = where

    # --- context manager -------------------------------------------------------------

    def __enter__(self) -> DsecEventsFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._owns and self._file is not None:
            self._file.close()
        self._file = None

    # --- facts ---------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._t)

    @property
    def t_start_us(self) -> int:
        """Absolute time of the first event (``t_offset`` when the file holds none)."""
        return self.t_offset + (self._time_at(0) if len(self) else 0)

    @property
    def t_end_us(self) -> int:
        """Absolute time of the last event (``t_offset`` when the file holds none)."""
        return self.t_offset + (self._time_at(len(self) - 1) if len(self) else 0)

    def _time_at(self, index: int) -> int:
        with damage_as_format_error(self._where, "cannot read events/t"):
            return int(times_us(self._t[index : index + 1], self._where, name="events/t")[0])

    # --- reading -------------------------------------------------------------------

    def index_range(self, t_start_us: int, t_end_us: int) -> tuple[int, int]:
        """Indices ``(i, j)`` of the events with ``t_start_us <= t < t_end_us`` (absolute us)."""
        n = len(self)
        rel_start, rel_end = int(t_start_us) - self.t_offset, int(t_end_us) - self.t_offset
        if n == 0 or rel_end <= 0 or rel_end <= rel_start:
            return 0, 0
        table = self._ms_to_idx
        lo, hi = 0, n
        if len(table):
            ms0 = min(max(rel_start // 1000, 0), len(table) - 1)
            lo = max(int(table[ms0]), 0)
            # ms_to_idx promises t[lo] >= 1000*ms0 and, being the first such index,
            # t[lo - 1] < 1000*ms0 <= rel_start; check the one value, fall back if broken.
            if lo > n or (lo > 0 and int(self._t[lo - 1]) >= rel_start):
                lo = 0
            ms1 = -(-rel_end // 1000)
            if ms1 < len(table):
                hi = min(int(table[ms1]), n)
                if hi < lo or (hi < n and int(self._t[hi]) < rel_end):
                    hi = n
        hi = max(hi, lo)
        chunk = np.asarray(self._t[lo:hi], dtype=np.int64)
        i = lo + int(np.searchsorted(chunk, max(rel_start, 0), side="left"))
        j = lo + int(np.searchsorted(chunk, rel_end, side="left"))
        return i, max(i, j)

    def read(self, t_start_us: int | None = None, t_end_us: int | None = None) -> Events:
        """The events with ``t_start_us <= t < t_end_us`` (absolute microseconds; None = open).

        Returns:
            Events with absolute int64 times, shape ``(E,)`` arrays.
        """
        check_window(t_start_us, t_end_us)
        if t_start_us is None and t_end_us is None:
            i, j = 0, len(self)
        else:
            lo = self.t_offset if t_start_us is None else int(t_start_us)
            hi = self.t_end_us + 1 if t_end_us is None else int(t_end_us)
            with damage_as_format_error(self._where, "cannot read the DSEC events"):
                i, j = self.index_range(lo, hi)
        with damage_as_format_error(self._where, "cannot read the DSEC events"):
            t = times_us(self._t[i:j], self._where, name="events/t")
            x, y, p = self._x[i:j], self._y[i:j], self._p[i:j]
        if (
            t.size
            and not INT64_MIN
            <= int(t.min()) + self.t_offset
            <= int(t.max()) + self.t_offset
            <= INT64_MAX
        ):
            raise FormatError(f"{self._where}: events/t + t_offset overflows int64 microseconds")
        try:
            return Events(x=x, y=y, t=t + self.t_offset, p=p, height=self.height, width=self.width)
        except EventsError as exc:
            raise FormatError(f"{self._where} holds invalid events: {exc}") from exc


def _t_offset(dataset: Any, where: str) -> int:
    """The scalar ``t_offset`` (integer microseconds)."""
    value = np.asarray(dataset[()])
    if value.size != 1 or value.dtype.kind not in "iuf":
        shown = f"{value.size} values" if value.size != 1 else f"dtype {value.dtype}"
        raise FormatError(f"{where}: t_offset must be one integer (microseconds), got {shown}")
    number = value.reshape(-1)[0]
    if not np.isfinite(number) or number != np.round(number) or abs(number) > MAX_ABS_TIME_US:
        raise FormatError(
            f"{where}: t_offset must be a whole number of microseconds within "
            f"+-{MAX_ABS_TIME_US:.3g}, got {number!r}"
        )
    return int(number)


def _ms_to_idx_table(dataset: Any, where: str) -> np.ndarray:
    """The ``ms_to_idx`` table as int64 ``(M,)``."""
    table = np.asarray(dataset[()])
    if table.ndim != 1 or (table.size and table.dtype.kind not in "iu"):
        raise FormatError(
            f"{where}: ms_to_idx must be a 1-D integer table, got shape {table.shape} of "
            f"dtype {table.dtype}"
        )
    return table.astype(np.int64)


def _size(given: int | None, stored: Any, default: int, name: str, where: str) -> int:
    """The caller's size, else the stored attribute (one whole number), else the default."""
    if given is not None:
        return int(given)
    if stored is None:
        return default
    value = np.asarray(stored)
    if value.size != 1 or value.dtype.kind not in "iu" or not 0 < int(value.reshape(-1)[0]):
        raise FormatError(
            f"{where}: its {name} attribute must be one positive integer, got {stored!r}"
        )
    return int(value.reshape(-1)[0])


def read_dsec(
    path: PathLike,
    *,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
) -> Events:
    """Read a DSEC-layout HDF5 file, optionally only a time window (absolute microseconds)."""
    with DsecEventsFile(path, height=height, width=width) as f:
        return f.read(t_start_us, t_end_us)


def ms_to_idx(t_rel_us: np.ndarray) -> np.ndarray:
    """DSEC's millisecond index of sorted relative times ``(E,)``: entry ``ms`` is the first
    index with ``t >= 1000 * ms``, for every ``ms`` with ``1000 * ms <= t[-1]``; uint64."""
    if len(t_rel_us) == 0:
        return np.zeros(0, dtype=np.uint64)
    n_ms = int(t_rel_us[-1]) // 1000 + 1
    bounds = np.arange(n_ms, dtype=np.int64) * 1000
    return np.searchsorted(t_rel_us, bounds, side="left").astype(np.uint64)


def _filter_options(compression: str | None, n: int) -> dict[str, Any]:
    if compression not in COMPRESSIONS:
        raise FormatError(f"compression must be one of {list(COMPRESSIONS)}, got {compression!r}")
    if compression is None or n == 0:  # HDF5 cannot chunk an empty dataset
        return {}
    chunks = (max(1, min(n, CHUNK_EVENTS)),)
    if compression == "gzip":
        return {"chunks": chunks, "compression": "gzip", "compression_opts": 4, "shuffle": True}
    import hdf5plugin

    cname = "zstd" if compression == "blosc:zstd" else "lz4"
    blosc = hdf5plugin.Blosc(cname=cname, clevel=5, shuffle=hdf5plugin.Blosc.SHUFFLE)
    return {"chunks": chunks, **blosc}


def write_dsec_events(
    group: Any,
    events: Events,
    *,
    t_offset_us: int | None = None,
    compression: str | None = "blosc",
) -> None:
    """Write ``events`` in the DSEC layout into an open h5py File or Group.

    Creates ``events/{x,y,t,p}``, ``t_offset`` and ``ms_to_idx`` in ``group``, and the
    ``height``/``width`` attributes of ``events``.

    Args:
        group: an h5py File or Group opened for writing.
        events: the stream; its times become uint32 offsets from ``t_offset_us``.
        t_offset_us: absolute time of relative zero; default the first event's time (0 when
            there are none). Must not be after the first event.
        compression: ``"blosc"`` (Blosc LZ4 through hdf5plugin, as DSEC), ``"blosc:zstd"``,
            ``"gzip"`` or None.

    Raises:
        EventsError: a time lies before ``t_offset_us`` or more than 2**32 - 1 us after it.
    """
    n = len(events)
    offset = int(t_offset_us) if t_offset_us is not None else (int(events.t[0]) if n else 0)
    t_rel = events.t - offset
    if n and t_rel[0] < 0:
        raise EventsError(
            f"t_offset_us={offset} is after the first event ({int(events.t[0])} us); DSEC "
            "stores times as unsigned offsets, so t_offset must be <= the first event time"
        )
    if n and t_rel[-1] > UINT32_MAX:
        raise EventsError(
            f"the DSEC layout stores times as uint32 microseconds after t_offset, at most "
            f"{UINT32_MAX} us (71.6 min); this stream spans {int(t_rel[-1])} us after "
            f"t_offset={offset}: split it into shorter recordings"
        )
    options = _filter_options(compression, n)
    ev_group = group.create_group("events")
    ev_group.create_dataset("x", data=events.x.astype(np.uint16, copy=False), **options)
    ev_group.create_dataset("y", data=events.y.astype(np.uint16, copy=False), **options)
    ev_group.create_dataset("t", data=t_rel.astype(np.uint32), **options)
    ev_group.create_dataset("p", data=(events.p > 0).astype(np.uint8), **options)
    ev_group.attrs["height"] = int(events.height)
    ev_group.attrs["width"] = int(events.width)
    group.create_dataset("t_offset", data=np.int64(offset))
    group.create_dataset("ms_to_idx", data=ms_to_idx(t_rel))


def write_dsec(
    events: Events,
    path: PathLike,
    *,
    t_offset_us: int | None = None,
    compression: str | None = "blosc",
) -> Path:
    """Write ``events`` to a new DSEC-layout HDF5 file at ``path`` (atomically); see
    :func:`write_dsec_events` for the options."""
    h5py = import_h5py()
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            write_dsec_events(f, events, t_offset_us=t_offset_us, compression=compression)
    return Path(path)
