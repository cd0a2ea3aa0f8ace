"""Disparity for every frame of a recording: one process, the model loaded once.

A recording is a sequence of left frames with their times and the right sensor's event stream,
rectified to the frames' grid. Two layouts are read:

- :class:`FolderRecording`: a folder of left images (sorted by name), a timestamps file (one
  time in microseconds per line, one per image, increasing) and one events file in any format
  :func:`evstereo.events.read` takes. A DSEC-layout HDF5 file is read window by window (only the
  events each frame needs); other formats are read once, over the span the frames need.
- :class:`DsecRecording`: one DSEC sequence folder (``images/left/rectified/*.png``,
  ``images/timestamps.txt``, ``events/right/events.h5`` with ``rectify_map.h5``,
  ``calibration/cam_to_cam.yaml``), through :class:`evstereo.data.dsec.DSEC`: the left RGB frame
  and the right events on the rectified cam1-cam3 pair. As that loader does, only frames whose
  event window lies inside the recording are used.

:func:`predict_recording` streams the frames through a
:class:`~evstereo.pipeline.StereoPipeline` (its one-pass ``disparity``: ``D^l`` only) and writes one disparity file per frame, a
``timestamps.txt`` and a colour preview into a staging folder renamed to the output folder at the
end, so a crash never leaves a folder that looks complete.

Examples:
    >>> from evstereo.pipeline import StereoPipeline  # doctest: +SKIP
    >>> recording = FolderRecording("left/", "left/timestamps.txt", "events.h5")  # doctest: +SKIP
    >>> predict_recording(StereoPipeline.load("default"), recording, "out/")  # doctest: +SKIP
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from evstereo.data.dsec import DSEC
from evstereo.errors import ConfigError, EmptyWindowError, FormatError, ShapeError
from evstereo.events import detect_format, read
from evstereo.events.io import DsecEventsFile
from evstereo.fileio import write_text_atomic
from evstereo.images import gray_of
from evstereo.inputs import RightStream, image_tensor
from evstereo.progress import track
from evstereo.rig.frames import IMAGE_SUFFIXES, read_timestamps
from evstereo.viz import colorize_disparity, contact_sheet, read_png, save_png, write_disparity_png

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.pipeline import StereoPipeline

DisparityFormat = Literal["png", "npy"]
PreviewKind = Literal["video", "strip", "none"]
STRIP_FRAMES = 12
"""Frames shown in a strip preview (evenly spaced over the recording)."""


def read_pair(
    left: str | os.PathLike[str],
    events: str | os.PathLike[str],
    *,
    assume_image_size: bool = False,
) -> tuple[np.ndarray, Events]:
    """A rectified pair from files: the left image as stored and the right sensor's events.

    Args:
        left: the left (intensity) image file.
        events: the events file (any format :func:`evstereo.events.read` takes).
        assume_image_size: the events file stores no sensor size (``.npy``, text): take the
            image's.

    Returns:
        ``(image, events)``: ``(H, W)`` or ``(H, W, 3)`` uint8/uint16, and events on ``H`` x ``W``.

    Raises:
        FormatError: a file is missing or unreadable.
        ShapeError: the image and the event sensor differ in size.
    """
    left, events = Path(left), Path(events)
    if not left.is_file():
        raise FormatError(f"no left image at {left}")
    if not events.is_file():
        raise FormatError(f"no events file at {events}")
    image = read_png(left)
    size = {"height": image.shape[0], "width": image.shape[1]} if assume_image_size else {}
    stream = read(events, **size)
    if (stream.height, stream.width) != image.shape[:2]:
        raise ShapeError(
            f"the left image {left} is {image.shape[0]}x{image.shape[1]} but the event sensor "
            f"of {events} is {stream.height}x{stream.width}; rectify the pair to one grid "
            "first with `evstereo rectify` (a file that stores no sensor size takes the "
            "smallest one holding its events: pass --assume-image-size)"
        )
    return image, stream


def read_image_pair(
    left: str | os.PathLike[str], right: str | os.PathLike[str]
) -> tuple[np.ndarray, np.ndarray]:
    """A rectified intensity pair from files: the left image as stored and the right image as
    ``(H, W)`` float32 luminance in [0, 1] (for an intensity-intensity model).

    Raises:
        FormatError: a file is missing or unreadable.
        ShapeError: the two images differ in size.
    """
    left, right = Path(left), Path(right)
    for path, what in ((left, "left"), (right, "right")):
        if not path.is_file():
            raise FormatError(f"no {what} image at {path}")
    image = read_png(left)
    other = read_png(right)
    if other.shape[:2] != image.shape[:2]:
        raise ShapeError(
            f"the left image {left} is {image.shape[0]}x{image.shape[1]} but the right image "
            f"{right} is {other.shape[0]}x{other.shape[1]}; rectify the pair to one grid first"
        )
    gray = other.astype(np.float32) / float(np.iinfo(other.dtype).max)
    if gray.ndim == 3:
        gray = gray_of(gray)
    return image, np.ascontiguousarray(gray, np.float32)


@dataclass(frozen=True)
class RecordingSample:
    """One frame of a recording.

    Attributes:
        name: the output's file stem (the left image's stem).
        t_us: the frame's time, microseconds on the event clock (the window's end).
        left: ``(H, W)`` or ``(H, W, 3)`` image, uint8/uint16 or float32 in [0, 1].
        events: the right events of ``[t_us - span, t_us)`` on the ``H`` x ``W`` grid.
    """

    name: str
    t_us: int
    left: np.ndarray
    events: Events


def _sorted_images(folder: Path) -> list[Path]:

    if not folder.is_dir():
        raise FormatError(f"no folder of left frames at {folder}")
    images = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not images:
        raise FormatError(f"{folder} holds no images ({', '.join(IMAGE_SUFFIXES)})")
    return images


def _frame_times(path: Path, count: int) -> np.ndarray:
    """``(count,)`` int64 us from a timestamps file, checked to be one per frame, increasing."""

    t = read_timestamps(path)
    if len(t) != count:
        raise FormatError(
            f"{path} holds {len(t)} timestamps for {count} left frames: give one time per "
            "frame (microseconds, one per line, in the frames' sorted name order)"
        )
    bad = np.flatnonzero(np.diff(t) <= 0)
    if len(bad):
        raise FormatError(
            f"{path}: timestamps must increase with the frames' sorted names; line {bad[0] + 2} "
            f"({t[bad[0] + 1]} us) is not after line {bad[0] + 1} ({t[bad[0]]} us)"
        )
    return t


class FolderRecording:
    """Left frames in a folder, their timestamps, and one events file (module docstring).

    Args:
        left: folder of left images, rectified, sorted by name.
        timestamps: the times file; default ``timestamps.txt`` in ``left`` or its parent.
        events: the right sensor's events file, rectified to the frames' grid.
        assume_image_size: the events file stores no sensor size (``.npy``, text): take the
            frames'.

    Raises:
        FormatError: a missing folder, file or timestamps, a count mismatch, unsorted times.
        ShapeError: the event sensor and the frames differ in size.
    """

    def __init__(
        self,
        left: str | os.PathLike[str],
        timestamps: str | os.PathLike[str] | None,
        events: str | os.PathLike[str],
        *,
        assume_image_size: bool = False,
    ) -> None:

        self.left_dir = Path(left)
        self.image_files = _sorted_images(self.left_dir)
        if timestamps is None:
            found = [
                p
                for p in (self.left_dir / "timestamps.txt", self.left_dir.parent / "timestamps.txt")
                if p.is_file()
            ]
            if not found:
                raise FormatError(
                    f"no timestamps.txt in {self.left_dir} or its parent: pass the timestamps "
                    "file (one time in microseconds per frame)"
                )
            timestamps = found[0]
        self.t_us = _frame_times(Path(timestamps), len(self.image_files))
        self.names = [p.stem for p in self.image_files]
        self.height, self.width = read_png(self.image_files[0]).shape[:2]
        self.events_path = Path(events)
        if not self.events_path.is_file():
            raise FormatError(f"no events file at {self.events_path}")
        self._format = detect_format(self.events_path)
        self._size = (self.height, self.width) if assume_image_size else (None, None)
        self._stream: Events | None = None
        self._stream_span: tuple[int, int] | None = None

    def __len__(self) -> int:
        return len(self.image_files)

    def _check_size(self, height: int, width: int) -> None:
        if (height, width) != (self.height, self.width):
            raise ShapeError(
                f"the left frames in {self.left_dir} are {self.height}x{self.width} but the event "
                f"sensor of {self.events_path} is {height}x{width}; rectify the events to the "
                "frames' grid first (`evstereo rectify`), or pass --assume-image-size for a file "
                "that stores no sensor size"
            )

    def samples(self, span_us: int) -> Iterator[RecordingSample]:
        """Every frame with the events of ``[t - span_us, t)``, in order."""

        height, width = self._size
        if self._format == "dsec":
            with DsecEventsFile(self.events_path, height=height, width=width) as source:
                self._check_size(source.height, source.width)
                for name, t, path in zip(self.names, self.t_us, self.image_files, strict=True):
                    events = source.read(int(t) - span_us, int(t))
                    yield RecordingSample(name, int(t), read_png(path), events)
            return
        span = (int(self.t_us[0]) - span_us, int(self.t_us[-1]))
        if self._stream is None or self._stream_span != span:
            self._stream = read(
                self.events_path,
                format=self._format,
                t_start_us=span[0],
                t_end_us=span[1],
                height=height,
                width=width,
            )
            self._stream_span = span
        stream = self._stream
        self._check_size(stream.height, stream.width)
        for name, t, path in zip(self.names, self.t_us, self.image_files, strict=True):
            yield RecordingSample(name, int(t), read_png(path), stream.window(int(t) - span_us, t))


class DsecRecording:
    """One DSEC sequence folder through :class:`evstereo.data.dsec.DSEC` (module docstring).

    Args:
        sequence: the ``<root>/<name>`` folder.
        size: ``(H, W)`` of the rectified cam1-cam3 pair; default cam3's (480 x 640).

    Raises:
        FormatError: a file of the layout is missing.
    """

    def __init__(self, sequence: str | os.PathLike[str], *, size: tuple[int, int] | None = None):
        self.sequence = Path(sequence)
        if not (self.sequence / "events").is_dir():
            raise FormatError(
                f"{self.sequence} is not a DSEC sequence folder (it has no events/ folder)"
            )
        self.size = size
        self._dataset = self._open(50_000)
        self.t_us = self._dataset.sequences[0].image_t

    def _open(self, span_us: int):

        return DSEC(
            self.sequence.parent,
            [self.sequence.name],
            with_ground_truth=False,
            num_bins=1,
            window_ms=span_us / 1e3,
            normalize_voxel=False,
            size=self.size,
        )

    def __len__(self) -> int:
        return len(self._dataset)

    def samples(self, span_us: int) -> Iterator[RecordingSample]:
        """Every frame whose window ``[t - span_us, t)`` lies inside the events, in order
        (``len`` counts them from this call on)."""
        if self._dataset.window_us != span_us:
            self._dataset = self._open(span_us)
        return self._iterate(self._dataset)

    @staticmethod
    def _iterate(dataset) -> Iterator[RecordingSample]:
        files = dataset.sequences[0].image_files
        for i in range(len(dataset)):
            sample = dataset[i]
            left = sample["left"].permute(1, 2, 0).numpy()  # (H, W, 3) float32 in [0, 1]
            name = files[sample["frame_index"]].stem
            yield RecordingSample(name, int(sample["t_us"]), left, sample["right_events"])


Recording = FolderRecording | DsecRecording


@dataclass
class RecordingResult:
    """What :func:`predict_recording` wrote.

    Attributes:
        out_dir: the output folder.
        files: the disparity files, one per frame, in frame order.
        empty: names of the frames whose window held no event (their map is all invalid).
        preview: the preview video or strip, or None.
        seconds: wall time of each frame (prediction and writing), seconds.
    """

    out_dir: Path
    files: list[Path] = field(default_factory=list)
    empty: list[str] = field(default_factory=list)
    preview: Path | None = None
    seconds: list[float] = field(default_factory=list)

    @property
    def frames_per_s(self) -> float:
        """Frames per second after the first frame (start-up excluded); NaN under two frames."""
        rest = self.seconds[1:]
        return len(rest) / sum(rest) if rest and sum(rest) > 0 else float("nan")


class _Preview:
    """Colour frames into an mp4 (OpenCV) or, when no video writer opens, a strip PNG."""

    def __init__(self, kind: PreviewKind, folder: Path, count: int, fps: float) -> None:
        self.kind, self.folder, self.fps = kind, folder, fps
        self.keep = set(np.linspace(0, count - 1, min(count, STRIP_FRAMES)).round().astype(int))
        self.writer = None
        self.strip: list[np.ndarray] = []
        self.path: Path | None = None
        self._index = 0

    def add(self, rgb: np.ndarray) -> None:
        import cv2

        if self.kind == "video" and self.writer is None and self.path is None:
            path = self.folder / "preview.mp4"
            height, width = rgb.shape[:2]
            writer = cv2.VideoWriter(
                str(path), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (width, height)
            )
            if writer.isOpened():
                self.writer, self.path = writer, path
            else:
                self.kind = "strip"  # no codec here: fall back to a strip of frames
        if self.writer is not None:
            self.writer.write(np.ascontiguousarray(rgb[..., ::-1]))
        elif self.kind == "strip" and self._index in self.keep:
            self.strip.append(rgb)
        self._index += 1

    def close(self) -> Path | None:

        if self.writer is not None:
            self.writer.release()
            return self.path
        if self.kind == "strip" and self.strip:
            self.path = self.folder / "preview.png"
            save_png(self.path, contact_sheet(self.strip, columns=min(4, len(self.strip))))
        return self.path


def _publish(staging: Path, out_dir: Path, overwrite: bool) -> None:
    """Rename ``staging`` to ``out_dir`` (an existing one is replaced only with ``overwrite``)."""
    if out_dir.exists():
        if not overwrite:
            raise ConfigError(f"{out_dir} exists: pass overwrite (--overwrite) or another folder")
        old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
        os.replace(out_dir, old / out_dir.name)
        os.replace(staging, out_dir)
        shutil.rmtree(old)
    else:
        os.replace(staging, out_dir)


def predict_recording(
    pipeline: StereoPipeline,
    recording: Recording,
    out_dir: str | os.PathLike[str],
    *,
    disparity_format: DisparityFormat = "png",
    preview: PreviewKind = "video",
    window_ms: float | None = None,
    overwrite: bool = False,
    stream: bool = False,
) -> RecordingResult:
    """Predict the left-view disparity of every frame and write them to ``out_dir``.

    Writes ``<name>.png`` (16-bit, ``round(256 d)``, 0 invalid: DSEC's convention) or
    ``<name>.npy`` (float32, NaN invalid) per frame, ``timestamps.txt`` (the frames' times, one
    per line, in the files' order) and ``preview.mp4`` (``preview="video"``; ``preview.png``, a
    strip of up to :data:`STRIP_FRAMES` frames, when no video codec is available, or with
    ``preview="strip"``). A frame whose window holds no event gets an all-invalid map.

    Args:
        pipeline: the predictor (loaded once): a :class:`StereoPipeline`, or one guided by
            SGBM's matches (:class:`evstereo.eval.guided.GuidedMatcher`).
        recording: a :class:`FolderRecording` or :class:`DsecRecording`.
        out_dir: the output folder (written as a staging folder beside it, renamed at the end).
        window_ms: the event window; default the model card's.
        overwrite: replace an existing ``out_dir``.
        stream: for a model with a reconstruction front end, keep the reconstructor's state
            from frame to frame (:class:`evstereo.inputs.RightStream`: one step per new window
            instead of the history windows of every frame): a cheaper right input, and a
            little less accurate than the per-frame way the model was trained with
            (``docs/results/streaming.md`` measures both).

    Raises:
        ConfigError: a bad option, ``stream`` for a model without a reconstructor, or
            ``out_dir`` exists without ``overwrite``.
        FormatError, ShapeError: from the recording.
    """

    if disparity_format not in ("png", "npy"):
        raise ConfigError(f"disparity_format must be 'png' or 'npy', got {disparity_format!r}")
    if preview not in ("video", "strip", "none"):
        raise ConfigError(f"preview must be 'video', 'strip' or 'none', got {preview!r}")
    out_dir = Path(out_dir)
    if out_dir.exists() and not overwrite:
        raise ConfigError(f"{out_dir} exists: pass overwrite (--overwrite) or another folder")
    window = float(window_ms if window_ms is not None else pipeline.inputs.window_ms)
    if window <= 0:
        raise ConfigError(f"window_ms must be > 0, got {window_ms}")
    window_us = round(window * 1e3)
    span_us = window_us * (1 + pipeline.inputs.recon_history)
    if stream and pipeline.reconstructor is None:
        raise ConfigError(
            f"stream carries a reconstructor's state from frame to frame; {pipeline.name} "
            f"({pipeline.describe()}) has no reconstructor and already reads one window a frame"
        )
    right_stream = RightStream(pipeline.front_end, window_ms=window) if stream else None
    samples = recording.samples(span_us)
    count = len(recording)
    if count == 0:
        raise FormatError("the recording has no frame whose event window lies inside its events")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    result = RecordingResult(out_dir)
    times: list[int] = []
    max_disp = float(pipeline.max_disp_px)
    try:
        previewer: _Preview | None = None
        for sample in track(samples, "predicting", total=count):
            start = time.perf_counter()
            if previewer is None and preview != "none":
                fps = _preview_fps(getattr(recording, "t_us", None))
                previewer = _Preview(preview, staging, count, fps)
            try:
                if right_stream is None:
                    d_left = pipeline.disparity(
                        sample.left, sample.events, t_end_us=sample.t_us, window_ms=window
                    )
                else:
                    right = right_stream.right_at(sample.events, t_end_us=sample.t_us)
                    left_t = image_tensor(sample.left, pipeline.inputs.left_channels)
                    guidance = pipeline.left_guidance(  # a guided model's hints of this window
                        sample.left, sample.events, t_end_us=sample.t_us, window_ms=window
                    )
                    d_left = pipeline.left_disparity(left_t, right, guidance=guidance)
                    d_left = d_left[0, 0].cpu().numpy()
            except EmptyWindowError:
                d_left = np.full(sample.left.shape[:2], np.nan, np.float32)
                result.empty.append(sample.name)
            path = staging / f"{sample.name}.{disparity_format}"
            if disparity_format == "png":
                write_disparity_png(path, d_left)
            else:
                np.save(path, d_left.astype(np.float32))
            if previewer is not None:
                previewer.add(colorize_disparity(d_left, max_disp=max_disp))
            result.files.append(out_dir / path.name)
            times.append(sample.t_us)
            result.seconds.append(time.perf_counter() - start)
        preview_path = previewer.close() if previewer is not None else None
        write_text_atomic(staging / "timestamps.txt", "".join(f"{t}\n" for t in times))
        _publish(staging, out_dir, overwrite)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    result.preview = out_dir / preview_path.name if preview_path is not None else None
    return result


def _preview_fps(t_us: np.ndarray | None) -> float:
    """The recording's frame rate from its times (10 when unknown), within [1, 60]."""
    if t_us is None or len(t_us) < 2:
        return 10.0
    return float(np.clip(1e6 / float(np.median(np.diff(t_us))), 1.0, 60.0))
