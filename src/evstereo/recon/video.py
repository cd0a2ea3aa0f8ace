"""Reconstruct a video from an event file: PNG frames and a contact sheet."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from evstereo.errors import ConfigError, EmptyWindowError
from evstereo.events import read
from evstereo.progress import track
from evstereo.recon.evaluate import resolve_reconstructor
from evstereo.viz import contact_sheet, save_png


@dataclass(frozen=True)
class ReconstructionResult:
    """What :func:`reconstruct_file` wrote."""

    frames: int
    height: int
    width: int
    model: str
    frame_paths: list[Path]
    contact_sheet: Path
    times_us: np.ndarray


def frame_times_us(t_first_us: int, t_last_us: int, interval_us: int) -> np.ndarray:
    """``(T,)`` int64 frame times ``t_first + k * interval`` for ``k >= 1`` up to ``t_last``
    (at least one frame, at ``t_last + 1`` when the stream is shorter than one interval).

    Examples:
        >>> frame_times_us(0, 100, 40).tolist()
        [40, 80]
    """
    if interval_us <= 0:
        raise ConfigError(f"the frame interval must be positive, got {interval_us} us")
    times = np.arange(t_first_us + interval_us, t_last_us + 1, interval_us, dtype=np.int64)
    return times if times.size else np.array([t_last_us + 1], dtype=np.int64)


def reconstruct_file(
    events_path: str | Path,
    out_dir: str | Path,
    *,
    model: str = "firenet",
    fps: float | None = None,
    window_ms: float | None = None,
    height: int | None = None,
    width: int | None = None,
    sheet_frames: int = 12,
    progress: bool = False,
    precision: str = "float32",
) -> ReconstructionResult:
    """Read an event file, reconstruct frames at a fixed rate, write them as PNGs.

    Writes ``frame_000000.png``, ... (8-bit gray) and ``contact_sheet.png`` (up to
    ``sheet_frames`` frames evenly spread, :func:`evstereo.viz.contact_sheet`) to ``out_dir``.

    Args:
        events_path: any file :func:`evstereo.events.read` reads.
        out_dir: output folder (created).
        model: ``filter``, ``firenet``, ``e2vid`` or a ``.safetensors`` file.
        fps, window_ms: the frame rate, or the interval in ms (one of them; default 50 fps).
        height, width: the sensor size, overriding the file's.
        precision: ``"float32"`` or ``"bfloat16"`` for the learned nets (the filter ignores it).

    Raises:
        ConfigError: both ``fps`` and ``window_ms``, or a non-positive one.
        EmptyWindowError: the file holds no events.
    """
    if fps is not None and window_ms is not None:
        raise ConfigError("give --fps or --window-ms, not both")
    interval_ms = window_ms if window_ms is not None else 1e3 / (fps if fps is not None else 50.0)
    if not interval_ms > 0:
        raise ConfigError(f"the frame interval must be positive, got {interval_ms} ms")
    events = read(events_path, height=height, width=width)
    if len(events) == 0:
        raise EmptyWindowError(f"{events_path} holds no events")
    rec = resolve_reconstructor(model, precision=precision)
    times = frame_times_us(int(events.t[0]), int(events.t[-1]), round(interval_ms * 1e3))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec.reset()
    starts = np.concatenate([[int(events.t[0])], times[:-1]])
    paths, images = [], []
    keep = set(np.linspace(0, len(times) - 1, min(sheet_frames, len(times))).round().astype(int))
    for k in (
        track(range(len(times)), f"reconstructing ({rec.name})") if progress else range(len(times))
    ):
        t0, t1 = int(starts[k]), int(times[k])
        voxel = rec.voxel_for(events.window(t0, t1), t0, t1)
        with torch.no_grad():
            image = rec.step(voxel, duration_us=float(t1 - t0))[0, 0].cpu().numpy()
        path = save_png(out / f"frame_{k:06d}.png", np.clip(image, 0.0, 1.0))
        paths.append(path)
        if k in keep:
            images.append(image)
    sheet = save_png(out / "contact_sheet.png", contact_sheet(images, columns=min(4, len(images))))
    return ReconstructionResult(
        len(times), events.height, events.width, rec.name, paths, sheet, times
    )
