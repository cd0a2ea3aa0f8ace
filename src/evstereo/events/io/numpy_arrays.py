"""NumPy files: ``.npy`` holding a structured array with fields ``x, y, t, p`` (t in
microseconds, p 0/1 or -1/+1), and ``.npz`` holding such an array under ``events`` (or the
four fields as separate arrays) with optional scalar ``height`` and ``width``.

An ``.npy`` file cannot store the sensor size: pass ``height``/``width`` when reading, or the
smallest size holding every event is used.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from evstereo.errors import EventsError, EvStereoError, FormatError
from evstereo.fileio import atomic_path

from ..container import Events
from ._common import NPY_MAGIC, ZIP_MAGIC, PathLike, Probe, check_window, sensor_size, window
from ._guards import DAMAGE_ERRORS, times_us

FIELDS = ("x", "y", "t", "p")


def sniff_npy(probe: Probe) -> bool:
    return probe.head.startswith(NPY_MAGIC)


def sniff_npz(probe: Probe) -> bool:
    if not probe.head.startswith(ZIP_MAGIC):
        return False
    try:
        with open(probe.path, "rb") as fh, zipfile.ZipFile(fh) as zf:
            names = set(zf.namelist())
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        return False
    return "events.npy" in names or all(f"{f}.npy" in names for f in FIELDS)


def _events(
    fields: dict[str, np.ndarray],
    stored: tuple[int, int] | None,
    height: int | None,
    width: int | None,
    path: PathLike,
) -> Events:
    try:
        t = times_us(fields["t"], path)
        h, w = sensor_size(height, width, stored, fields["x"], fields["y"])
        return Events(x=fields["x"], y=fields["y"], t=t, p=fields["p"], height=h, width=w)
    except EventsError as exc:
        raise EventsError(f"{path}: {exc}") from exc


def _structured_fields(array: np.ndarray, path: PathLike) -> dict[str, np.ndarray]:
    names = array.dtype.names or ()
    missing = [f for f in FIELDS if f not in names]
    if array.ndim != 1 or missing:
        raise FormatError(
            f"{path}: expected a 1-D structured array with fields {list(FIELDS)}, got "
            f"shape {array.shape} with fields {list(names)}"
        )
    return {f: array[f] for f in FIELDS}


def _scalar_size(archive: np.lib.npyio.NpzFile, name: str, path: PathLike) -> int:
    value = archive[name]
    if value.size != 1 or value.dtype.kind not in "iu":
        raise FormatError(
            f"{path}: '{name}' must be one integer, got shape {value.shape} of dtype {value.dtype}"
        )
    return int(value.reshape(-1)[0])


def _search(t: np.ndarray, bound: int, path: PathLike) -> int:
    if t.dtype.kind not in "iuf":
        raise FormatError(f"{path}: the times (t) must be numbers, got dtype {t.dtype}")
    return int(np.searchsorted(t, bound, side="left"))


def read_npy(
    path: PathLike,
    *,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
) -> Events:
    """Read a structured ``.npy`` array of events (memory-mapped, so a window reads little)."""
    check_window(t_start_us, t_end_us)
    if Path(path).is_file() and Path(path).stat().st_size == 0:
        raise FormatError(f"{path} is empty: a .npy file holds at least its header")
    try:
        array = np.load(path, mmap_mode="r", allow_pickle=False)
        fields = _structured_fields(array, path)
        if t_start_us is not None or t_end_us is not None:
            t = np.asarray(fields["t"])
            i = 0 if t_start_us is None else _search(t, t_start_us, path)
            j = len(t) if t_end_us is None else _search(t, t_end_us, path)
            fields = {f: v[i : max(i, j)] for f, v in fields.items()}
        fields = {f: np.array(v) for f, v in fields.items()}
    except EvStereoError:
        raise
    except FileNotFoundError as exc:
        raise FormatError(f"no such file: {path}") from exc
    except DAMAGE_ERRORS as exc:
        raise FormatError(
            f"{path} is not a readable .npy file (truncated or damaged?): {exc}"
        ) from exc
    return window(_events(fields, None, height, width, path), t_start_us, t_end_us)


def read_npz(
    path: PathLike,
    *,
    t_start_us: int | None = None,
    t_end_us: int | None = None,
    height: int | None = None,
    width: int | None = None,
) -> Events:
    """Read events from an ``.npz`` archive (``events`` structured, or ``x, y, t, p``)."""
    check_window(t_start_us, t_end_us)
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as archive:
            if "events" in archive:
                fields = _structured_fields(archive["events"], path)
            elif all(f in archive for f in FIELDS):
                fields = {f: archive[f] for f in FIELDS}
            else:
                raise FormatError(
                    f"{path}: expected an array 'events' or arrays {list(FIELDS)}, found "
                    f"{sorted(archive.files)}"
                )
            fields = {f: np.asarray(v) for f, v in fields.items()}
            stored = None
            if "height" in archive and "width" in archive:
                stored = (
                    _scalar_size(archive, "height", path),
                    _scalar_size(archive, "width", path),
                )
    except EvStereoError:
        raise
    except FileNotFoundError as exc:
        raise FormatError(f"no such file: {path}") from exc
    except DAMAGE_ERRORS as exc:
        raise FormatError(
            f"{path} is not a readable .npz archive (truncated or damaged?): {exc}"
        ) from exc
    return window(_events(fields, stored, height, width, path), t_start_us, t_end_us)


def write_npy(events: Events, path: PathLike) -> Path:
    """Write ``events`` as a structured ``.npy`` (fields x, y uint16, t int64 us, p int8 ±1)."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.save(fh, events.to_structured(), allow_pickle=False)
    return Path(path)


def write_npz(events: Events, path: PathLike, *, compressed: bool = True) -> Path:
    """Write ``events`` as an ``.npz`` with ``events`` (structured), ``height``, ``width``."""
    save = np.savez_compressed if compressed else np.savez
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        save(
            fh,
            events=events.to_structured(),
            height=np.int64(events.height),
            width=np.int64(events.width),
        )
    return Path(path)
