"""A tiny reconstruction data set in the layout of ``evstereo simulate``, for the tests."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from evstereo.events import Events
from evstereo.events.io.dsec import write_dsec_events

HEIGHT, WIDTH, FRAMES = 16, 24, 5


def write_tiny_set(root: Path, sequences: int = 2, seed: int = 0) -> Path:
    """A data set in the layout of ``evstereo simulate``: random events, a gradient target."""
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    entries = []
    for i in range(sequences):
        frame_t = 10_000 + 20_000 * np.arange(FRAMES, dtype=np.int64)
        gray = np.linspace(0.1, 0.9, WIDTH, dtype=np.float32)[None, None, :] + np.zeros(
            (FRAMES, HEIGHT, 1), np.float32
        )
        n = 2000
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
        entries.append({"file": name, "frames": FRAMES})
    (root / "index.json").write_text(json.dumps({"sequences": entries}))
    return root
