"""Helpers shared by the format modules: probing files, optional imports, windows, sizes."""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from evstereo.errors import EventsError, FormatError, MissingDependencyError

from ..container import Events

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
NPY_MAGIC = b"\x93NUMPY"
ZIP_MAGIC = b"PK\x03\x04"
AEDAT4_MAGIC = b"#!AER-DAT4.0"
HEAD_BYTES = 4096

PathLike = str | os.PathLike[str]


def import_optional(module: str, package: str, feature: str) -> ModuleType:
    """Import an optional decoder, or raise MissingDependencyError naming the ``formats`` extra."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(package, extra="formats", feature=feature) from exc


def import_h5py() -> ModuleType:
    """h5py with the hdf5plugin filters (Blosc, used by DSEC) registered."""
    import h5py
    import hdf5plugin  # noqa: F401  (registers the Blosc/Zstd filters with HDF5)

    return h5py


def open_hdf5(path: PathLike, mode: str = "r") -> Any:
    """Open an HDF5 file, turning h5py's OSError (truncated, damaged, not HDF5) into FormatError."""
    h5py = import_h5py()
    try:
        return h5py.File(path, mode)
    except FileNotFoundError as exc:
        raise FormatError(f"no such file: {path}") from exc
    except OSError as exc:
        raise FormatError(
            f"cannot open {path} as HDF5 (truncated or damaged file?): {exc}"
        ) from exc


def require_keys(group: Any, keys: tuple[str, ...], layout: str, where: str) -> None:
    """Raise FormatError naming every key of ``layout`` missing from the HDF5 ``group``."""
    missing = [k for k in keys if k not in group]
    if missing:
        found = sorted(group.keys())[:12]
        raise FormatError(
            f"{where} is not in the {layout} layout: missing {missing} "
            f"(expected {list(keys)}; found top-level keys {found})"
        )
    h5py = import_h5py()
    for key in keys:
        item = group.get(key, getclass=True)
        if item is not h5py.Dataset:
            raise FormatError(
                f"{where}: {key} of the {layout} layout must be a dataset, got "
                f"{getattr(item, '__name__', item)} (a damaged file?)"
            )


class Probe:
    """Lazy facts about one file for the format sniffers: its first bytes and, for HDF5, an
    open handle (opened once, closed by :meth:`close`)."""

    def __init__(self, path: PathLike) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FormatError(f"no such file: {self.path}")
        with open(self.path, "rb") as fh:
            self.head = fh.read(HEAD_BYTES)
        self._h5: Any = None

    @property
    def is_hdf5(self) -> bool:
        return self.head.startswith(HDF5_SIGNATURE)

    def hdf5_has(self, *keys: str) -> bool:
        """True when the file is HDF5 and holds every one of ``keys``."""
        if not self.is_hdf5:
            return False
        if self._h5 is None:
            self._h5 = open_hdf5(self.path)
        return all(k in self._h5 for k in keys)

    def close(self) -> None:
        if self._h5 is not None:
            self._h5.close()
            self._h5 = None


def window(events: Events, t_start_us: int | None, t_end_us: int | None) -> Events:
    """The events with ``t_start_us <= t < t_end_us`` (either bound may be None = open)."""
    if t_start_us is None and t_end_us is None:
        return events
    lo = np.iinfo(np.int64).min if t_start_us is None else int(t_start_us)
    hi = np.iinfo(np.int64).max if t_end_us is None else int(t_end_us)
    return events.window(lo, hi)


def check_window(t_start_us: int | None, t_end_us: int | None) -> None:
    if t_start_us is not None and t_end_us is not None and t_end_us < t_start_us:
        raise EventsError(f"window end {t_end_us} us is before its start {t_start_us} us")


def sensor_size(
    height: int | None,
    width: int | None,
    stored: tuple[int, int] | None,
    x: np.ndarray,
    y: np.ndarray,
) -> tuple[int, int]:
    """The sensor size: the caller's ``height``/``width`` first, then the file's own, then the
    smallest size holding every event (``max + 1``; 1 for an empty stream)."""
    if (height is None) != (width is None):
        raise EventsError(f"give both height and width or neither, got {height=}, {width=}")
    if height is not None and width is not None:
        return int(height), int(width)
    if stored is not None:
        return int(stored[0]), int(stored[1])
    h = int(y.max()) + 1 if len(y) else 1
    w = int(x.max()) + 1 if len(x) else 1
    return h, w
