"""The demo: a short synthetic recording made on the spot, written and visualised.

``run_demo(out_dir)`` renders a moving textured pattern, simulates the events an event camera would
see, writes them in the DSEC HDF5 layout, and saves the voxel grid and event images as PNG.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evstereo.events import Events


@dataclass(frozen=True)
class DemoResult:
    """What :func:`run_demo` wrote."""

    out_dir: Path
    events_path: Path
    images: dict[str, Path]
    num_events: int
    duration_us: int


def moving_pattern(
    height: int, width: int, num_frames: int, *, speed_px_per_frame: float = 0.4, seed: int = 0
) -> np.ndarray:
    """Frames of a smooth random texture translating diagonally.

    Returns:
        ``(T, H, W)`` float32 linear intensity in [0.05, 0.95].
    """
    rng = np.random.default_rng(seed)
    size = 2 * max(height, width) + int(speed_px_per_frame * num_frames) + 8
    import cv2

    noise = rng.random((size // 8 + 1, size // 8 + 1)).astype(np.float32)
    texture = cv2.resize(noise, (size, size), interpolation=cv2.INTER_CUBIC)
    texture = cv2.GaussianBlur(texture, (0, 0), 2.0)
    texture = (texture - texture.min()) / max(float(np.ptp(texture)), 1e-6)
    frames = np.empty((num_frames, height, width), dtype=np.float32)
    for k in range(num_frames):
        shift = speed_px_per_frame * k
        matrix = np.float32([[1, 0, shift], [0, 1, 0.6 * shift]])
        frames[k] = cv2.warpAffine(
            texture, matrix, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
        )
    return 0.05 + 0.9 * frames


def run_demo(out_dir: str | Path, *, height: int = 128, width: int = 160, seed: int = 0) -> DemoResult:
    """Make a synthetic recording in ``out_dir`` and visualise it.

    Writes ``events.h5`` (DSEC layout), ``voxel_grid.png`` (5 bins side by side),
    ``event_image.png`` (ON red, OFF blue) and ``frame.png`` (the last intensity frame).
    """
    from evstereo.events import to_voxel_grid, write
    from evstereo.sim import EventSimulator
    from evstereo.viz import render_events, save_png, voxel_to_image

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    num_frames, frame_period_us = 100, 1000
    frames = moving_pattern(height, width, num_frames, seed=seed)
    times_us = np.arange(num_frames, dtype=np.int64) * frame_period_us
    simulator = EventSimulator.from_preset("clean", height=height, width=width, seed=seed)
    events: Events = simulator.simulate(frames, times_us)
    events_path = out / "events.h5"
    write(events, events_path)
    window = events.window(times_us[-1] - 50_000, times_us[-1] + 1)
    images = {
        "frame": out / "frame.png",
        "event_image": out / "event_image.png",
        "voxel_grid": out / "voxel_grid.png",
    }
    save_png(images["frame"], frames[-1])
    save_png(images["event_image"], render_events(window))
    save_png(images["voxel_grid"], voxel_to_image(to_voxel_grid(window, num_bins=5)))
    return DemoResult(
        out_dir=out,
        events_path=events_path,
        images=images,
        num_events=len(events),
        duration_us=events.duration_us,
    )
