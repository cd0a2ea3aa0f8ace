"""Frames with exposure times, and the events that belong to each frame.

A frame camera exposes frame ``i`` from ``t_start_us[i]`` to ``t_end_us[i]``; its reference time
(what ``images/timestamps.txt`` of most datasets gives) is the middle of the exposure,
:attr:`Frames.t_us`. All times are microseconds on the *event camera's* clock: shift frame times
by the offset that :mod:`evstereo.rig.sync` estimates before slicing.

Slicing functions return views of the event arrays (binary search through
:meth:`Events.window <evstereo.events.Events.window>`), never copies:

- :func:`events_during_exposure` — the events of frame ``i``'s exposure (EDI deblurring).
- :func:`events_between` — from frame ``i`` to frame ``i + 1`` (reference times; interpolation,
  contrast-threshold estimation).
- :func:`events_before` — a window of fixed length ending at a time (voxel grids for stereo).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evstereo.errors import EventsError, FormatError, ShapeError
from evstereo.events import Events

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".pgm")


class LazyImages(Sequence[np.ndarray]):
    """A sequence of images loaded on access from files (grayscale float32 ``(H, W)`` in [0, 1],
    or ``(H, W, 3)`` RGB with ``gray=False``)."""

    def __init__(self, paths: Sequence[str | os.PathLike[str]], *, gray: bool = True) -> None:
        self.paths = [Path(p) for p in paths]
        self.gray = gray

    def __len__(self) -> int:
        return len(self.paths)

    def __getitem__(self, index):  # type: ignore[override]
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        return load_image(self.paths[index], gray=self.gray)


def load_image(path: str | os.PathLike[str], *, gray: bool = True) -> np.ndarray:
    """An image file as float32 in [0, 1]: ``(H, W)`` when ``gray``, else ``(H, W, 3)`` RGB.

    Raises:
        FormatError: the file cannot be read as an image.
    """
    import cv2

    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise FormatError(f"cannot read {path} as an image")
    scale = float(np.iinfo(raw.dtype).max) if raw.dtype.kind in "ui" else 1.0
    image = raw.astype(np.float32) / scale
    if image.ndim == 3:
        image = image[..., :3][..., ::-1]  # BGR(A) -> RGB
        if gray:
            image = image @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    elif not gray:
        image = np.repeat(image[..., None], 3, axis=2)
    return np.ascontiguousarray(image)


@dataclass(frozen=True, eq=False)
class Frames:
    """Frames of an intensity camera with their exposure intervals.

    Args:
        t_start_us: ``(N,)`` exposure start of each frame, µs, non-decreasing.
        t_end_us: ``(N,)`` exposure end, µs, ``>= t_start_us`` (equal: an instantaneous frame).
        images: ``N`` images (a list, an array ``(N, H, W[, 3])`` or a lazy
            :class:`LazyImages`), or None for timestamps only.

    Raises:
        ShapeError: lengths differ.
        EventsError: times are not sorted, or an exposure ends before it starts.

    Examples:
        >>> frames = Frames.from_timestamps([1000, 2000, 3000], exposure_us=200)
        >>> frames.t_start_us.tolist(), frames.t_us.tolist()
        ([900, 1900, 2900], [1000, 2000, 3000])
    """

    t_start_us: np.ndarray
    t_end_us: np.ndarray
    images: Sequence[np.ndarray] | np.ndarray | None = None

    def __post_init__(self) -> None:
        start = np.asarray(self.t_start_us, dtype=np.int64).reshape(-1)
        end = np.asarray(self.t_end_us, dtype=np.int64).reshape(-1)
        if start.shape != end.shape:
            raise ShapeError(
                f"t_start_us and t_end_us differ in length: {len(start)} and {len(end)}"
            )
        if self.images is not None and len(self.images) != len(start):
            raise ShapeError(f"{len(self.images)} images for {len(start)} timestamps")
        if np.any(end < start):
            i = int(np.argmax(end < start))
            raise EventsError(
                f"frame {i}: exposure ends at {end[i]} us before it starts at {start[i]} us"
            )
        if np.any(start[1:] < start[:-1]):
            i = int(np.argmax(start[1:] < start[:-1]))
            raise EventsError(
                f"frame times must be sorted: frame {i} starts at {start[i]} us, frame {i + 1} at "
                f"{start[i + 1]} us"
            )
        object.__setattr__(self, "t_start_us", start)
        object.__setattr__(self, "t_end_us", end)

    @classmethod
    def from_timestamps(
        cls,
        t_us: Sequence[int] | np.ndarray,
        exposure_us: int | Sequence[int] | np.ndarray = 0,
        images: Sequence[np.ndarray] | np.ndarray | None = None,
    ) -> Frames:
        """Frames whose exposures are centred on ``t_us`` and last ``exposure_us`` (a number or
        one per frame)."""
        t = np.asarray(t_us, dtype=np.int64).reshape(-1)
        exposure = np.broadcast_to(np.asarray(exposure_us, dtype=np.int64), t.shape)
        start = t - exposure // 2
        return cls(start, start + exposure, images)

    def __len__(self) -> int:
        return len(self.t_start_us)

    @property
    def t_us(self) -> np.ndarray:
        """``(N,)`` int64 reference time of each frame: the middle of its exposure, µs."""
        return self.t_start_us + (self.t_end_us - self.t_start_us) // 2

    @property
    def exposure_us(self) -> np.ndarray:
        """``(N,)`` int64 exposure durations, µs."""
        return self.t_end_us - self.t_start_us

    def image(self, i: int) -> np.ndarray:
        """The image of frame ``i`` (loaded now if lazy).

        Raises:
            ShapeError: these frames carry no images.
        """
        if self.images is None:
            raise ShapeError("these Frames hold timestamps only, no images")
        return np.asarray(self.images[_check_index(self, i)])

    def shifted(self, dt_us: int) -> Frames:
        """The same frames with ``dt_us`` added to every time (e.g. a clock offset)."""
        return Frames(self.t_start_us + int(dt_us), self.t_end_us + int(dt_us), self.images)


def _check_index(frames: Frames, i: int, last: int | None = None) -> int:
    n = len(frames) if last is None else last
    if not -n <= i < n:
        raise EventsError(f"frame index {i} out of range for {n} frames")
    return i % n


def events_during_exposure(events: Events, frames: Frames, i: int) -> Events:
    """The events with ``t_start_us[i] <= t < t_end_us[i]``: those of frame ``i``'s exposure.

    Returns:
        A view of ``events`` (possibly empty).

    Raises:
        EventsError: ``i`` is not a valid frame index (negative indices count from the end).
    """
    i = _check_index(frames, i)
    return events.window(int(frames.t_start_us[i]), int(frames.t_end_us[i]))


def events_between(events: Events, frames: Frames, i: int) -> Events:
    """The events with ``t_us[i] <= t < t_us[i + 1]``, from frame ``i`` to frame ``i + 1``
    (reference times, i.e. mid-exposure).

    Raises:
        EventsError: ``i`` is not in ``[0, N - 2]`` (or ``-N+1..-1``).
    """
    if len(frames) < 2:
        raise EventsError(f"events_between needs at least two frames, got {len(frames)}")
    i = _check_index(frames, i, last=len(frames) - 1)
    t = frames.t_us
    return events.window(int(t[i]), int(t[i + 1]))


def events_before(events: Events, t_us: int, window_us: int) -> Events:
    """The events with ``t_us - window_us <= t < t_us`` (e.g. the 50 ms before a frame).

    Raises:
        EventsError: ``window_us`` is negative.
    """
    if window_us < 0:
        raise EventsError(f"window_us must be >= 0, got {window_us}")
    return events.window(int(t_us) - int(window_us), int(t_us))


def read_timestamps(path: str | os.PathLike[str]) -> np.ndarray:
    """Timestamps from a text file, one per line (first column; ``#`` comments and a
    non-numeric header skipped), as int64 µs. Values with a decimal point and all below 1e6
    are taken as seconds.

    Raises:
        FormatError: the file is missing or holds no numbers.
    """
    path = Path(path)
    if not path.is_file():
        raise FormatError(f"timestamp file {path} does not exist")
    values: list[str] = []
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip().replace(",", " ")
        if line:
            values.append(line.split()[0])
    try:
        numbers = np.array([float(v) for v in values if v[0] in "+-.0123456789"])
    except ValueError as exc:
        raise FormatError(f"{path}: cannot parse timestamps: {exc}") from exc
    if numbers.size == 0:
        raise FormatError(f"{path} holds no timestamps")
    if any("." in v for v in values) and np.abs(numbers).max() < 1e6:
        numbers = numbers * 1e6
    return np.rint(numbers).astype(np.int64)


def read_frames(
    path: str | os.PathLike[str],
    *,
    exposure_us: int = 0,
    gray: bool = True,
) -> Frames:
    """Frames from a folder of images with a ``timestamps.txt`` (sorted file names, one
    timestamp per image; DSEC and MVSEC exports), or from a timestamps file alone.

    A file ``exposure_timestamps*.txt`` in the folder with two columns (start, end µs, as DSEC
    ships) sets the exposures; otherwise they are ``exposure_us`` centred on the timestamps.

    Raises:
        FormatError: no timestamps, or their count differs from the number of images.
    """
    path = Path(path)
    if path.is_file():
        return Frames.from_timestamps(read_timestamps(path), exposure_us)
    if not path.is_dir():
        raise FormatError(f"{path} is neither a folder of frames nor a timestamps file")
    stamps = [p for p in (path / "timestamps.txt", path.parent / "timestamps.txt") if p.is_file()]
    if not stamps:
        raise FormatError(f"no timestamps.txt in {path} or its parent")
    t = read_timestamps(stamps[0])
    paths = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if len(paths) != len(t):
        raise FormatError(f"{path}: {len(paths)} images but {len(t)} timestamps in {stamps[0]}")
    images = LazyImages(paths, gray=gray)
    exposure_files = sorted(path.glob("exposure_timestamps*.txt"))
    if exposure_files:
        table = np.loadtxt(exposure_files[0], comments="#", delimiter=",", ndmin=2)
        if table.shape != (len(t), 2):
            raise FormatError(f"{exposure_files[0]} must have {len(t)} rows of 'start, end'")
        return Frames(table[:, 0].astype(np.int64), table[:, 1].astype(np.int64), images)
    return Frames.from_timestamps(t, exposure_us, images)
