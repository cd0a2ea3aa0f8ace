"""A tiny reconstruction data set in the layout of ``evstereo simulate``, for the tests."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from evstereo.events import Events
from evstereo.events.io.dsec import write_dsec_events

HEIGHT, WIDTH, FRAMES = 16, 24, 5


def write_tiny_set(
    root: Path,
    sequences: int = 2,
    seed: int = 0,
    *,
    frames: int = FRAMES,
    events_per_sequence: int = 2000,
    moving_bar: bool = False,
) -> Path:
    """A data set in the layout of ``evstereo simulate`` (events at the root, ``frame_t_us``,
    ``right/gray``, ``index.json``), ``frames`` frames 20 ms apart, random events. The target is
    a horizontal gradient, or with ``moving_bar`` a bright bar moving right over a vertical one
    (something a net can learn to follow)."""
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    entries = []
    for i in range(sequences):
        frame_t = 10_000 + 20_000 * np.arange(frames, dtype=np.int64)
        gray = _moving_bar(frames, i) if moving_bar else _gradient(frames)
        n = events_per_sequence
        events = Events(
            x=rng.integers(0, WIDTH, n).astype(np.uint16),
            y=rng.integers(0, HEIGHT, n).astype(np.uint16),
            t=np.sort(rng.integers(0, int(frame_t[-1]), n)).astype(np.int64),
            p=rng.choice(np.array([-1, 1], np.int8), n),
            height=HEIGHT,
            width=WIDTH,
        )
        name = f"seq_{i:05d}.h5"
        with h5py.File(root / name, "w") as f:
            write_dsec_events(f, events, t_offset_us=0, compression=None)
            f.create_dataset("frame_t_us", data=frame_t)
            f.create_dataset("right/gray", data=gray)
            f.attrs["height"], f.attrs["width"] = HEIGHT, WIDTH
        entries.append({"file": name, "frames": frames})
    (root / "index.json").write_text(json.dumps({"sequences": entries}))
    return root


def _gradient(frames: int) -> np.ndarray:
    row = np.linspace(0.1, 0.9, WIDTH, dtype=np.float32)
    return np.broadcast_to(row, (frames, HEIGHT, WIDTH)).copy()


def _moving_bar(frames: int, sequence: int) -> np.ndarray:
    cols = np.arange(WIDTH)[None, None, :]
    centre = (3 + 2 * np.arange(frames) + sequence)[:, None, None]
    gray = 0.2 + 0.05 * np.arange(HEIGHT)[None, :, None] / HEIGHT + 0.0 * cols
    gray = np.broadcast_to(gray, (frames, HEIGHT, WIDTH)).astype(np.float32)
    gray[np.broadcast_to(np.abs(cols - centre) < 2, gray.shape)] = 0.8
    return gray
