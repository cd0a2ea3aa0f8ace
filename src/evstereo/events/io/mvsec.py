"""MVSEC ``{sequence}_data.hdf5`` events (reader only).

Layout: ``davis/{left,right}/events``, an ``(E, 4)`` float64 dataset of rows
``[x, y, t seconds, p -1/+1]``; the DAVIS 346 sensor is 260x346 (height x width).
"""

from __future__ import annotations

import numpy as np

from evstereo.errors import EventsError, FormatError

from ..container import Events
from ._common import PathLike, Probe, check_window, open_hdf5, require_keys, sensor_size, window
from ._guards import damage_as_format_error, times_us

MVSEC_HEIGHT, MVSEC_WIDTH = 260, 346
CAMERAS = ("left", "right")


def sniff(probe: Probe) -> bool:
    return probe.hdf5_has("davis/left/events") or probe.hdf5_has("davis/right/events")


def read_mvsec(
    path: PathLike,
    *,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
    camera: str = "left",
) -> Events:
    """Read one camera's events of an MVSEC data file; times become int64 microseconds.

    Only the time column is read whole; the other columns are read for the window's rows.

    Args:
        camera: ``"left"`` or ``"right"``.
    """
    if camera not in CAMERAS:
        raise FormatError(f"camera must be one of {list(CAMERAS)}, got {camera!r}")
    check_window(t_start_us, t_end_us)
    key = f"davis/{camera}/events"
    with open_hdf5(path) as f, damage_as_format_error(path, f"cannot read the MVSEC {key}"):
        require_keys(f, (key,), f"MVSEC ({camera} camera)", str(path))
        data = f[key]
        if data.ndim != 2 or data.shape[1] != 4:
            raise FormatError(f"{path}: {key} must have shape (E, 4), got {data.shape}")
        t = times_us(data[:, 2], path, unit_us=1e6, name=f"{key}[:, 2]")
        i, j = 0, len(t)
        if t_start_us is not None:
            i = int(np.searchsorted(t, t_start_us, side="left"))
        if t_end_us is not None:
            j = max(i, int(np.searchsorted(t, t_end_us, side="left")))
        rows = np.asarray(data[i:j])
    x, y = rows[:, 0], rows[:, 1]
    h, w = sensor_size(height, width, (MVSEC_HEIGHT, MVSEC_WIDTH), x, y)
    try:
        events = Events(x=x, y=y, t=t[i:j], p=rows[:, 3], height=h, width=w)
    except EventsError as exc:
        raise FormatError(f"{path} holds invalid events: {exc}") from exc
    return window(events, t_start_us, t_end_us)
