"""Plain-text events, as in the Event Camera Dataset: one event per line ``t x y p``.

``t`` is in seconds (decimal, microsecond resolution), ``x``, ``y`` integer pixels, ``p`` 0/1
(-1/+1 accepted). An optional first line ``width height`` gives the sensor size.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from evstereo.errors import ConfigError, EventsError, FormatError
from evstereo.fileio import atomic_path

from ..container import Events
from ._common import PathLike, Probe, check_window, sensor_size, window
from ._guards import times_us

CHUNK_BYTES = 1 << 22


def sniff(probe: Probe) -> bool:
    """Text has no magic number: it is recognised by its extension only."""
    return False


def _parse_header(line: bytes) -> tuple[int, int] | None:
    parts = line.split()
    if len(parts) == 2 and all(p.isdigit() for p in parts):
        return int(parts[0]), int(parts[1])
    return None


def _bad_line(chunk: bytes, first_line_no: int, path: PathLike) -> FormatError:
    """Find the first line of ``chunk`` that is not ``t x y p`` (error path only)."""
    for k, line in enumerate(chunk.split(b"\n")):
        parts = line.split()
        try:
            ok = len(parts) == 4 and all(np.isfinite(float(v)) for v in parts)
        except ValueError:
            ok = False
        if not ok and line.strip():
            shown = line[:60].decode("utf-8", errors="replace")
            return FormatError(
                f"{path}, line {first_line_no + k}: expected an event 't x y p' (four numbers), "
                f"got {shown!r}"
            )
    return FormatError(f"{path}: blank lines among the events near line {first_line_no}")


def _parse_chunk(chunk: bytes, first_line_no: int, path: PathLike) -> np.ndarray:
    """Parse whole lines ``chunk`` (ending in a newline) into an ``(E, 4)`` float64 array."""
    n_lines = chunk.count(b"\n")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            values = np.fromstring(chunk, sep=" ")  # noqa: NPY201 (text mode is supported)
    except (ValueError, DeprecationWarning):
        values = None
    if values is None or values.size != 4 * n_lines:
        raise _bad_line(chunk, first_line_no, path)
    return values.reshape(n_lines, 4)


def read_text(
    path: PathLike,
    *,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
    chunk_bytes: int = CHUNK_BYTES,
) -> Events:
    """Read a ``t x y p`` text file in chunks of ``chunk_bytes``; stops early once past
    ``t_end_us`` (times are sorted).

    Raises:
        FormatError: a line is not four numbers (the message names the line).
        EventsError: times are not sorted, coordinates or polarities are invalid.
    """
    check_window(t_start_us, t_end_us)
    if int(chunk_bytes) < 1:
        raise ConfigError(f"chunk_bytes must be at least 1, got {chunk_bytes}")
    parts: list[np.ndarray] = []
    stored = None
    line_no = 1
    with open(path, "rb") as fh:
        first = fh.readline()
        header = _parse_header(first)
        if header is not None:
            stored = (header[1], header[0])
            pending = b""
            line_no = 2
        else:
            pending = first
        while True:
            block = fh.read(chunk_bytes)
            data = pending + block
            if not block:
                if data.strip():
                    data = data if data.endswith(b"\n") else data + b"\n"
                    parts.append(_parse_chunk(data, line_no, path))
                break
            cut = data.rfind(b"\n") + 1
            whole, pending = data[:cut], data[cut:]
            if whole:
                rows = _parse_chunk(whole, line_no, path)
                line_no += len(rows)
                parts.append(rows)
                if t_end_us is not None and rows.size and rows[-1, 0] * 1e6 >= t_end_us:
                    break
    rows = np.concatenate(parts) if parts else np.zeros((0, 4))
    t = times_us(rows[:, 0], path, unit_us=1e6)
    p = rows[:, 3]
    if p.size and not np.all(np.isin(p, (0.0, 1.0, -1.0))):
        raise EventsError(f"{path}: polarity must be 0/1 (or -1/+1), got {np.unique(p)[:6]}")
    try:
        h, w = sensor_size(height, width, stored, rows[:, 1], rows[:, 2])
        events = Events(
            x=rows[:, 1],
            y=rows[:, 2],
            t=t,
            p=np.where(p > 0, 1, -1).astype(np.int8),
            height=h,
            width=w,
        )
    except EventsError as exc:
        raise EventsError(f"{path}: {exc}") from exc
    return window(events, t_start_us, t_end_us)


def write_text(events: Events, path: PathLike, *, header: bool = True) -> Path:
    """Write ``events`` as ``t x y p`` lines (t seconds with 6 decimals, p 0/1), after a
    ``width height`` line when ``header`` is true; atomically.

    Raises:
        EventsError: a time is negative (the decimal form holds non-negative times only).
    """
    if len(events) and events.t[0] < 0:
        raise EventsError(
            f"text files hold non-negative times only, got t={int(events.t[0])} us; "
            "shift the stream with events.shifted(dt_us)"
        )
    table = np.empty((len(events), 5), dtype=np.int64)  # (E, 5): s, us, x, y, p
    table[:, 0], table[:, 1] = np.divmod(events.t, 1_000_000)
    table[:, 2], table[:, 3] = events.x, events.y
    table[:, 4] = events.p > 0
    with atomic_path(path) as tmp, open(tmp, "w", encoding="ascii") as fh:
        if header:
            fh.write(f"{events.width} {events.height}\n")
        np.savetxt(fh, table, fmt="%d.%06d %d %d %d")
    return Path(path)
