"""The E2VID / event_utils HDF5 layout.

Layout: datasets ``events/xs``, ``events/ys``, ``events/ts``, ``events/ps``. ``ts`` is in
seconds (float64), as event_utils writes it, unless a ``time_unit`` (or ``t_unit``/``unit``)
attribute on the dataset, the ``events`` group or the file says ``"us"``, ``"ms"`` or ``"ns"``.
``ps`` is 0/1 or -1/+1. The sensor size is read from a ``sensor_resolution`` attribute
``(height, width)`` or ``height``/``width`` attributes when present.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from evstereo.errors import EventsError, FormatError
from evstereo.fileio import atomic_path

from ..container import Events
from ._common import (
    PathLike,
    Probe,
    check_window,
    import_h5py,
    open_hdf5,
    require_keys,
    sensor_size,
    window,
)
from ._guards import damage_as_format_error, times_us

KEYS = ("events/xs", "events/ys", "events/ts", "events/ps")
UNIT_ATTRS = ("time_unit", "t_unit", "unit")
US_PER_UNIT = {"s": 1e6, "ms": 1e3, "us": 1.0, "ns": 1e-3}


def sniff(probe: Probe) -> bool:
    return probe.hdf5_has("events/xs", "events/ts")


def _attr(objects: tuple[Any, ...], names: tuple[str, ...]) -> Any:
    for obj in objects:
        for name in names:
            if name in obj.attrs:
                value = obj.attrs[name]
                return value.decode() if isinstance(value, bytes) else value
    return None


def _to_us(ts: np.ndarray, unit: str, where: str) -> np.ndarray:
    if unit not in US_PER_UNIT:
        raise FormatError(f"{where}: time unit must be one of {list(US_PER_UNIT)}, got {unit!r}")
    if ts.ndim != 1:
        raise FormatError(f"{where}: events/ts must be 1-D, got shape {ts.shape}")
    return times_us(ts, where, unit_us=US_PER_UNIT[unit], name="events/ts")


def _stored_size(stored: Any, where: str) -> tuple[int, int] | None:
    if stored is None:
        return None
    values = np.asarray(stored).reshape(-1)
    if values.size < 2 or values.dtype.kind not in "iuf" or not np.all(np.isfinite(values[:2])):
        raise FormatError(
            f"{where}: sensor_resolution (or height/width) must be two whole numbers "
            f"(height, width), got {stored!r}"
        )
    return int(values[0]), int(values[1])


def read_event_utils(
    path: PathLike,
    *,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
) -> Events:
    """Read an event_utils / E2VID HDF5 file; times become int64 microseconds."""
    check_window(t_start_us, t_end_us)
    with open_hdf5(path) as f, damage_as_format_error(path, "cannot read the event_utils layout"):
        require_keys(f, KEYS, "event_utils (E2VID) events", str(path))
        group = f["events"]
        ts_set = group["ts"]
        unit = _attr((ts_set, group, f), UNIT_ATTRS) or "s"
        t = _to_us(ts_set[()], str(unit), str(path))
        i, j = 0, len(t)
        if t_start_us is not None:
            i = int(np.searchsorted(t, t_start_us, side="left"))
        if t_end_us is not None:
            j = max(i, int(np.searchsorted(t, t_end_us, side="left")))
        x, y, p = (np.asarray(group[k][i:j]) for k in ("xs", "ys", "ps"))
        stored = _attr((group, f), ("sensor_resolution",))
        if stored is None and "height" in f.attrs and "width" in f.attrs:
            stored = (f.attrs["height"], f.attrs["width"])
        size = _stored_size(stored, str(path))
    h, w = sensor_size(height, width, size, x, y)
    try:
        events = Events(x=x, y=y, t=t[i:j], p=p, height=h, width=w)
    except EventsError as exc:
        raise FormatError(f"{path} holds invalid events: {exc}") from exc
    return window(events, t_start_us, t_end_us)


def write_event_utils_events(group: Any, events: Events, *, time_unit: str = "s") -> None:
    """Write ``events`` in the event_utils layout into an open h5py File or Group.

    Args:
        time_unit: ``"s"`` (float64 seconds, as event_utils) or ``"us"`` (int64, recorded in
            the ``time_unit`` attribute of ``events/ts``).
    """
    if time_unit not in ("s", "us"):
        raise FormatError(f"time_unit must be 's' or 'us', got {time_unit!r}")
    g = group.create_group("events")
    g.create_dataset("xs", data=events.x.astype(np.int16 if events.width < 32768 else np.uint16))
    g.create_dataset("ys", data=events.y.astype(np.int16 if events.height < 32768 else np.uint16))
    ts = events.t / 1e6 if time_unit == "s" else events.t
    g.create_dataset("ts", data=ts)
    g["ts"].attrs["time_unit"] = time_unit
    g.create_dataset("ps", data=(events.p > 0).astype(np.uint8))
    group.attrs["sensor_resolution"] = np.array([events.height, events.width], dtype=np.int64)
    group.attrs["num_events"] = len(events)
    group.attrs["num_pos"] = int(np.count_nonzero(events.p > 0))
    group.attrs["num_neg"] = int(np.count_nonzero(events.p < 0))


def write_event_utils(events: Events, path: PathLike, *, time_unit: str = "s") -> Path:
    """Write ``events`` to a new event_utils-layout HDF5 file at ``path`` (atomically)."""
    h5py = import_h5py()
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            write_event_utils_events(f, events, time_unit=time_unit)
    return Path(path)
