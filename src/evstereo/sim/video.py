"""Events from a user's video: frame readers, optical-flow upsampling, streaming simulation.

Sources:

- a folder of images (``.png``, ``.jpg``, ``.jpeg``, ``.bmp``, ``.tif``, ``.tiff``, ``.pgm``,
  ``.ppm``; 8 or 16 bit, gray or colour), taken in sorted name order. Times come from an
  optional ``timestamps.txt`` in the folder, one time per image and line (blank lines and
  ``#`` comments skipped): lines with a decimal point or an exponent are **seconds**, whole
  numbers are **microseconds** (DSEC's ``images/timestamps.txt``). Without the file, ``fps``
  gives ``t_i = round(i * 1e6 / fps)``.
- a video file read by OpenCV; times from ``fps`` or else the file's frame rate.

Frames become float32 *linear* luminance in [0, 1]: the sRGB transfer curve is undone and
colour is weighted with Rec. 709 (0.2126 R + 0.7152 G + 0.0722 B).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from evstereo.errors import ConfigError, FormatError, ShapeError
from evstereo.events.container import Events, _trusted
from evstereo.progress import track
from evstereo.sim.simulator import EventSimulator

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")
TIMESTAMPS_FILE = "timestamps.txt"


def to_linear_luminance(image: np.ndarray) -> np.ndarray:
    """Linear luminance of an image as OpenCV reads it.

    Args:
        image: ``(H, W)`` gray or ``(H, W, 3|4)`` BGR(A); uint8, uint16 or float in [0, 1],
            sRGB-encoded.

    Returns:
        ``(H, W)`` float32 in [0, 1].
    """
    if image.dtype == np.uint8:
        values = image.astype(np.float32) / 255.0
    elif image.dtype == np.uint16:
        values = image.astype(np.float32) / 65535.0
    elif image.dtype.kind == "f":
        values = np.clip(image.astype(np.float32), 0.0, 1.0)
    else:
        raise ShapeError(f"images must be uint8, uint16 or float, got dtype {image.dtype}")
    linear = np.where(values <= 0.04045, values / 12.92, ((values + 0.055) / 1.055) ** 2.4).astype(
        np.float32
    )
    if linear.ndim == 2:
        return linear
    if linear.ndim == 3 and linear.shape[2] in (3, 4):
        b, g, r = linear[..., 0], linear[..., 1], linear[..., 2]
        return np.clip(0.2126 * r + 0.7152 * g + 0.0722 * b, 0.0, 1.0).astype(np.float32)
    raise ShapeError(f"images must be (H, W) or (H, W, 3|4), got shape {image.shape}")


def _read_timestamps(path: Path, count: int) -> np.ndarray:
    lines = [ln.split("#")[0].strip() for ln in path.read_text(encoding="utf-8").splitlines()]
    tokens = [ln for ln in lines if ln]
    if len(tokens) != count:
        raise FormatError(f"{path} holds {len(tokens)} times but the folder has {count} images")
    try:
        if any(re.search(r"[.eE]", tok) for tok in tokens):
            times = np.round(np.array([float(tok) for tok in tokens]) * 1e6).astype(np.int64)
        else:
            times = np.array([int(tok) for tok in tokens], dtype=np.int64)
    except ValueError as exc:
        raise FormatError(f"{path}: not a number per line ({exc})") from None
    if count > 1 and np.any(np.diff(times) <= 0):
        raise FormatError(f"{path}: times must increase strictly")
    return times


def _fps_times(count: int, fps: float | None, what: str) -> np.ndarray:
    if fps is None or not math.isfinite(fps) or fps <= 0:
        raise ConfigError(f"{what} has no frame times: give a frame rate (--fps N)")
    times = np.round(np.arange(count) * (1e6 / fps)).astype(np.int64)
    if count > 1 and np.any(np.diff(times) <= 0):
        raise ConfigError(f"fps {fps} is too high for microsecond times")
    return times


def _image_files(folder: Path) -> list[Path]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise FormatError(f"{folder} holds no images ({', '.join(IMAGE_SUFFIXES)})")
    return files


def iter_frames(
    source: str | os.PathLike[str], fps: float | None = None
) -> tuple[int | None, Iterator[tuple[np.ndarray, int]]]:
    """Frames of ``source`` one at a time (memory bounded).

    Returns:
        ``(count, iterator)``: the number of frames (``None`` when a video does not say) and
        an iterator of ``(frame (H, W) float32 linear luminance, t_us int)``.

    Raises:
        FormatError: missing source, unreadable image or video, bad ``timestamps.txt``.
        ConfigError: no times (no ``timestamps.txt`` and no ``fps``).
        ShapeError: images of different sizes.
    """
    path = Path(source)
    if path.is_dir():
        files = _image_files(path)
        stamps = path / TIMESTAMPS_FILE
        if stamps.is_file() and fps is None:
            times = _read_timestamps(stamps, len(files))
        else:
            times = _fps_times(len(files), fps, f"image folder {path}")
        return len(files), _folder_frames(files, times)
    if not path.is_file():
        raise FormatError(f"{path} is neither an image folder nor a video file")
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise FormatError(f"OpenCV cannot open {path} as a video")
    rate = fps if fps is not None else capture.get(cv2.CAP_PROP_FPS)
    if not rate or not math.isfinite(rate) or rate <= 0:
        capture.release()
        raise ConfigError(f"video {path} does not state its frame rate: give --fps N")
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) or None
    return count, _video_frames(capture, float(rate))


def _folder_frames(files: list[Path], times: np.ndarray) -> Iterator[tuple[np.ndarray, int]]:
    shape = None
    for file, t_us in zip(files, times, strict=True):
        image = cv2.imread(str(file), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise FormatError(f"OpenCV cannot read the image {file}")
        frame = to_linear_luminance(image)
        if shape is not None and frame.shape != shape:
            raise ShapeError(f"{file} is {frame.shape}, the first image {shape}")
        shape = frame.shape
        yield frame, int(t_us)


def _video_frames(capture: cv2.VideoCapture, fps: float) -> Iterator[tuple[np.ndarray, int]]:
    try:
        index = 0
        while True:
            ok, image = capture.read()
            if not ok:
                break
            yield to_linear_luminance(image), round(index * 1e6 / fps)
            index += 1
    finally:
        capture.release()


def read_frames(
    source: str | os.PathLike[str], fps: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """All frames of an image folder or video file.

    Returns:
        ``frames`` ``(T, H, W)`` float32 linear luminance in [0, 1] and ``times_us`` ``(T,)``
        int64 (see the module docstring for how times are found).
    """
    _, frames = iter_frames(source, fps)
    items = list(frames)
    if not items:
        raise FormatError(f"{source} holds no frames")
    return np.stack([f for f, _ in items]), np.array([t for _, t in items], dtype=np.int64)


# --- optical-flow upsampling --------------------------------------------------------------


def _flow(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Farneback flow from ``a`` to ``b`` (linear frames), ``(H, W, 2)`` float32 pixels."""

    def to8(x: np.ndarray) -> np.ndarray:  # perceptual coding for the flow's matching
        return np.clip(np.power(x, 1 / 2.2) * 255.0 + 0.5, 0, 255).astype(np.uint8)

    return cv2.calcOpticalFlowFarneback(to8(a), to8(b), None, 0.5, 3, 15, 3, 5, 1.2, 0)


def _warp(image: np.ndarray, flow: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``image`` sampled at ``x + flow(x)`` (bilinear, edges replicated)."""
    maps = grid + flow
    return cv2.remap(image, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, cv2.BORDER_REPLICATE)


def interpolate_pair(
    a: np.ndarray,
    b: np.ndarray,
    t0_us: int,
    t1_us: int,
    *,
    max_motion_px: float = 0.5,
    max_inserted: int = 64,
) -> list[tuple[np.ndarray, int]]:
    """The frames to insert between ``a`` at ``t0_us`` and ``b`` at ``t1_us``.

    The number inserted is ``ceil(m / max_motion_px) - 1`` for the largest flow magnitude
    ``m`` (capped by ``max_inserted`` and the microseconds available). A frame at fraction
    ``s`` warps both ends to ``s`` (flows approximated from the forward and backward flows as
    in Super SloMo) and blends them with weights ``1 - s`` and ``s``.

    Args:
        a, b: ``(H, W)`` float32 linear frames.

    Returns:
        ``[(frame (H, W) float32, t_us), ...]`` strictly between the two times, in order.
    """
    if max_motion_px <= 0:
        raise ConfigError(f"max_motion_px must be > 0, got {max_motion_px}")
    forward = _flow(a, b)
    motion = float(np.sqrt((forward**2).sum(axis=2)).max())
    inserted = min(math.ceil(motion / max_motion_px) - 1, max_inserted, t1_us - t0_us - 1)
    if inserted <= 0:
        return []
    backward = _flow(b, a)
    height, width = a.shape
    grid = np.dstack(np.meshgrid(np.arange(width), np.arange(height))).astype(np.float32)
    out = []
    for k in range(1, inserted + 1):
        s = k / (inserted + 1)
        to_a = -(1 - s) * s * forward + s * s * backward
        to_b = (1 - s) ** 2 * forward - s * (1 - s) * backward
        frame = (1 - s) * _warp(a, to_a, grid) + s * _warp(b, to_b, grid)
        out.append(
            (np.clip(frame, 0.0, 1.0).astype(np.float32), t0_us + round(s * (t1_us - t0_us)))
        )
    return out


def upsample_frames(
    frames: np.ndarray, times_us: np.ndarray, max_motion_px: float = 0.5, max_inserted: int = 64
) -> tuple[np.ndarray, np.ndarray]:
    """Insert flow-interpolated frames wherever the motion between two frames exceeds
    ``max_motion_px`` (see :func:`interpolate_pair`).

    Args:
        frames: ``(T, H, W)`` float32 linear intensity.
        times_us: ``(T,)`` int64, strictly increasing.

    Returns:
        ``(frames (T', H, W) float32, times_us (T',) int64)`` with ``T' >= T``; the input
        frames are kept unchanged at their times.
    """
    frames = np.asarray(frames, dtype=np.float32)
    times = np.asarray(times_us, dtype=np.int64)
    if frames.ndim != 3 or times.shape != (len(frames),):
        raise ShapeError(
            f"frames (T, H, W) and times_us (T,) expected, got {frames.shape} and {times.shape}"
        )
    out_frames, out_times = [frames[0]], [int(times[0])]
    for i in range(1, len(frames)):
        for frame, t in interpolate_pair(
            frames[i - 1],
            frames[i],
            int(times[i - 1]),
            int(times[i]),
            max_motion_px=max_motion_px,
            max_inserted=max_inserted,
        ):
            out_frames.append(frame)
            out_times.append(t)
        out_frames.append(frames[i])
        out_times.append(int(times[i]))
    return np.stack(out_frames), np.array(out_times, dtype=np.int64)


def events_from_video(
    source: str | os.PathLike[str],
    simulator: EventSimulator | str = "clean",
    max_motion_px: float = 0.5,
    *,
    fps: float | None = None,
    seed: int = 0,
    max_inserted: int = 64,
    threads: int | None = None,
) -> Events:
    """Simulate the events of an image folder or video file, streaming (one frame pair and
    its inserted frames in memory at a time), with a progress bar.

    Args:
        simulator: an :class:`EventSimulator` of the frames' size, or a preset name (built
            with ``seed`` and ``threads`` at the frames' size).
        max_motion_px: upsample wherever the flow moves more than this between frames;
            ``math.inf`` disables upsampling.

    Returns:
        the events, sorted by time, on the frames' ``H`` x ``W`` sensor.
    """
    count, frames = iter_frames(source, fps)
    items = track(frames, f"simulating {Path(source).name}", total=count)
    first = next(iter(items), None)
    if first is None:
        raise FormatError(f"{source} holds no frames")
    prev, t_prev = first
    height, width = prev.shape
    if isinstance(simulator, str):
        simulator = EventSimulator.from_preset(simulator, height, width, seed, threads=threads)
    if (simulator.height, simulator.width) != (height, width):
        raise ShapeError(
            f"the simulator is {simulator.height}x{simulator.width}, the frames {height}x{width}"
        )
    simulator.reset(prev, t_prev)
    parts = []
    for frame, t_us in items:
        if frame.shape != prev.shape:
            raise ShapeError(f"frame at {t_us} us is {frame.shape}, the first {prev.shape}")
        inserted = []
        if math.isfinite(max_motion_px):
            inserted = interpolate_pair(
                prev, frame, t_prev, t_us, max_motion_px=max_motion_px, max_inserted=max_inserted
            )
        batch = [*inserted, (frame, t_us)]
        part = simulator.advance(
            np.stack([sub for sub, _ in batch]), np.array([t for _, t in batch], np.int64)
        )
        if len(part):
            parts.append(part)
        prev, t_prev = frame, t_us
    if not parts:
        return Events.empty(height, width)
    return _trusted(
        *(np.concatenate([getattr(p, f) for p in parts]) for f in "xytp"), height, width
    )
