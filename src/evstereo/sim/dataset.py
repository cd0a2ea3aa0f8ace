"""Synthetic intensity-event stereo sequences: generation and HDF5 files.

One sequence = one scene (:func:`evstereo.sim.scene.generate_scene`) rendered over time:

* the left (intensity) camera at ``frames`` times ``t_k = lead + k / fps``, sharp and with
  exposure blur (the mean of sub-frames in linear radiance over ``[t_k - T/2, t_k + T/2]``);
* the right (event) camera's linear luminance from ``t = 0`` to the last frame time, in equal
  sub-steps short enough that no scene point moves more than ``max_subframe_motion_px``
  between two of them (from the scene's largest image-space speed), fed to the event
  simulator as a stream; the right gray frame at every ``t_k`` is one of these sub-frames;
* exact disparity ``D^l`` and ``D^r`` at every ``t_k``.

File layout: see ``docs/synthetic-data.md`` and :func:`write_sequence`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import h5py
import numpy as np

from evstereo.config import to_dict
from evstereo.errors import ConfigError
from evstereo.events.container import Events
from evstereo.fileio import atomic_path, write_text_atomic
from evstereo.sim.render import (
    Photometry,
    disparity_of,
    max_image_speed_px_s,
    render_view,
    steps_for_motion,
)
from evstereo.sim.rig import StereoRig
from evstereo.sim.scene import FAMILIES, generate_scene

FORMAT_NAME = "evstereo-synthetic-stereo"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class SimConfig:
    """A synthetic data set (loaded from ``configs/sim/*.yaml``).

    Args:
        name: the data set's name.
        family: scene family, ``pretrain`` or ``target``.
        rig: rig preset (:meth:`StereoRig.preset`).
        height, width: render at another size with the preset's field of view and baseline
            (:meth:`StereoRig.resized`); both or neither.
        sequences: number of sequences.
        seed: master seed; sequence ``i`` uses ``SeedSequence([seed, i])``.
        frames: left frames per sequence.
        fps: left frame rate, Hz.
        exposure_ms: left exposure time (blurred frames), milliseconds.
        lead_ms: events simulated before the first left frame, milliseconds.
        supersample: sub-samples per pixel side for the left camera.
        right_supersample: sub-samples per pixel side for the right camera.
        max_subframe_motion_px: largest motion between two sub-frames, pixels.
        max_subframes_per_frame: cap on right sub-frames per left frame interval.
        event_preset: :class:`evstereo.sim.EventSimulator` preset name.
        left_gain, left_gamma, right_gain: the cameras' photometry (:class:`Photometry`).
        compression: HDF5 compression of the arrays (``blosc`` needs hdf5plugin to read).
        preview: write ``seq_XXXXX.png`` (left frame | events | disparity) beside each file.
    """

    name: str = "synth"
    family: Literal["pretrain", "target"] = "pretrain"
    rig: str = "cpu"
    height: int | None = None
    width: int | None = None
    sequences: int = 20
    seed: int = 0
    frames: int = 10
    fps: float = 25.0
    exposure_ms: float = 12.0
    lead_ms: float = 50.0
    supersample: int = 3
    right_supersample: int = 2
    max_subframe_motion_px: float = 0.5
    max_subframes_per_frame: int = 64
    event_preset: str = "clean"
    left_gain: float = 0.9
    left_gamma: float = 2.2
    right_gain: float = 0.8
    compression: Literal["gzip", "blosc", "none"] = "gzip"
    preview: bool = True

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ConfigError(f"family must be one of {sorted(FAMILIES)}, got {self.family!r}")
        if self.rig not in StereoRig.preset_names():
            raise ConfigError(f"rig must be one of {StereoRig.preset_names()}, got {self.rig!r}")
        if (self.height is None) != (self.width is None):
            raise ConfigError("give both height and width, or neither")
        if self.height is not None and (self.height < 2 or self.width < 2):
            raise ConfigError(f"height and width must be >= 2, got {self.height}x{self.width}")
        for name in ("sequences", "frames", "supersample", "right_supersample"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("fps", "exposure_ms", "lead_ms", "max_subframe_motion_px"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.exposure_ms * 1e-3 * self.fps > 1.0:
            raise ConfigError(
                f"exposure_ms={self.exposure_ms} is longer than a frame interval at {self.fps} fps"
            )

    @property
    def photometry(self) -> Photometry:
        """The cameras' gains and response."""
        return Photometry(self.left_gain, self.left_gamma, self.right_gain)

    def make_rig(self) -> StereoRig:
        """The rig: the preset, resized when ``height`` and ``width`` are set."""
        rig = StereoRig.preset(self.rig)
        if self.height is not None and self.width is not None:
            rig = rig.resized(self.height, self.width)
        return rig


@dataclass(frozen=True)
class Sequence:
    """One rendered sequence (``T`` left frames, ``H`` x ``W``).

    Attributes:
        frame_t_us: ``(T,)`` int64 left frame times (exposure centres), microseconds.
        exposure_start_us, exposure_end_us: ``(T,)`` int64.
        left_sharp: ``(T, H, W, 3)`` float32 in [0, 1], left camera values at ``t_k``.
        left_blurred: ``(T, H, W, 3)`` float32 in [0, 1], mean over the exposure.
        right_gray: ``(T, H, W)`` float32 in [0, 1], right sensor's linear value at ``t_k``.
        disparity_left, disparity_right: ``(T, H, W)`` float32 pixels, NaN where no surface.
        events: the right camera's events from ``t = 0`` to the last frame time.
        right_subframe_t_us: ``(K,)`` int64 times of the right sub-frames.
        max_speed_px_s: the scene's largest image-space speed.
    """

    frame_t_us: np.ndarray
    exposure_start_us: np.ndarray
    exposure_end_us: np.ndarray
    left_sharp: np.ndarray
    left_blurred: np.ndarray
    right_gray: np.ndarray
    disparity_left: np.ndarray
    disparity_right: np.ndarray
    events: Events
    right_subframe_t_us: np.ndarray
    max_speed_px_s: float


def sequence_seeds(seed: int, index: int) -> tuple[np.random.Generator, int]:
    """The scene generator and the event simulator's seed of sequence ``index``."""
    scene_seq, events_seq = np.random.SeedSequence([int(seed), int(index)]).spawn(2)
    return np.random.default_rng(scene_seq), int(events_seq.generate_state(1)[0])


def simulate_sequence(config: SimConfig, index: int, *, threads: int | None = None) -> Sequence:
    """Render sequence ``index`` of ``config`` and simulate its right events (deterministic:
    the same arrays whatever ``threads``, the event simulator's thread count)."""
    from evstereo.sim.simulator import EventSimulator

    rig = config.make_rig()
    photometry = config.photometry
    rng, events_seed = sequence_seeds(config.seed, index)
    scene = generate_scene(config.family, rig, rng)

    lead_us = round(config.lead_ms * 1e3)
    interval_us = round(1e6 / config.fps)
    exposure_us = round(config.exposure_ms * 1e3)
    frame_t = lead_us + interval_us * np.arange(config.frames, dtype=np.int64)
    t_end_s = (frame_t[-1] + exposure_us / 2) * 1e-6
    speed = max_image_speed_px_s(scene, rig, 0.0, t_end_s)

    # right camera: sub-frames between anchors 0, t_0, t_1, ... (frame times are sub-frames)
    anchors = np.concatenate([[0], frame_t])
    sub_t = [np.zeros(1, np.int64)]
    for a, b in zip(anchors[:-1], anchors[1:], strict=True):
        n = steps_for_motion(speed, (b - a) * 1e-6, config.max_subframe_motion_px)
        n = min(n, config.max_subframes_per_frame * max(1, math.ceil((b - a) / interval_us)))
        n = min(n, int(b - a))
        sub_t.append(a + np.round((b - a) * np.arange(1, n + 1) / n).astype(np.int64))
    right_t = np.concatenate(sub_t)
    is_frame = np.isin(right_t, frame_t)

    simulator = EventSimulator.from_preset(
        config.event_preset, rig.height, rig.width, seed=events_seed, threads=threads
    )
    parts: list[Events] = []
    right_gray, disparity_right = [], []
    for j, t_us in enumerate(right_t):
        view = render_view(
            scene,
            rig,
            t_us * 1e-6,
            camera="right",
            supersample=config.right_supersample,
            color=False,
        )
        frame = photometry.right_response(view.image)
        if j == 0:
            simulator.reset(frame, int(t_us))
        else:
            ev = simulator.step(frame, int(t_us))
            if len(ev):
                parts.append(ev)
        if is_frame[j]:
            right_gray.append(frame)
            disparity_right.append(disparity_of(view.depth_m, rig))
    events = Events.concatenate(parts) if parts else Events.empty(rig.height, rig.width)

    # left camera: sharp frame at t_k and the exposure's odd number of sub-frames around it
    n_exp = steps_for_motion(speed, exposure_us * 1e-6, config.max_subframe_motion_px)
    n_exp = min(n_exp, config.max_subframes_per_frame) | 1
    offsets_us = np.round(exposure_us * ((np.arange(n_exp) + 0.5) / n_exp - 0.5)).astype(np.int64)
    sharp, blurred, disparity_left = [], [], []
    for t_us in frame_t:
        radiance_sum = None
        for off in offsets_us:
            view = render_view(
                scene, rig, (t_us + off) * 1e-6, camera="left", supersample=config.supersample
            )
            radiance_sum = view.image if radiance_sum is None else radiance_sum + view.image
            if off == 0:
                sharp.append(photometry.left_response(view.image))
                disparity_left.append(disparity_of(view.depth_m, rig))
        blurred.append(photometry.left_response(radiance_sum / n_exp))

    return Sequence(
        frame_t_us=frame_t,
        exposure_start_us=frame_t - exposure_us // 2,
        exposure_end_us=frame_t - exposure_us // 2 + exposure_us,
        left_sharp=np.stack(sharp),
        left_blurred=np.stack(blurred),
        right_gray=np.stack(right_gray),
        disparity_left=np.stack(disparity_left),
        disparity_right=np.stack(disparity_right),
        events=events,
        right_subframe_t_us=right_t,
        max_speed_px_s=speed,
    )


def _array_options(compression: str) -> dict:
    if compression == "none":
        return {}
    if compression == "blosc":
        import hdf5plugin

        return dict(hdf5plugin.Blosc(cname="lz4", clevel=5, shuffle=hdf5plugin.Blosc.SHUFFLE))
    return {"compression": "gzip", "compression_opts": 4, "shuffle": True}


def write_sequence(path: str | Path, sequence: Sequence, config: SimConfig, index: int) -> Path:
    """Write one sequence to an HDF5 file (atomically).

    Layout (``T`` frames, ``H`` x ``W``):

    * root: the right events in the DSEC layout, ``events/{x,y,t,p}`` (uint16, uint16,
      uint32 µs after ``t_offset``, uint8 0/1), ``t_offset`` (int64, 0), ``ms_to_idx``;
    * ``frame_t_us`` ``(T,)`` int64: left frame times (exposure centres);
    * ``left/sharp``, ``left/blurred`` ``(T, H, W, 3)`` uint8 (``round(255 v)``),
      ``left/exposure_start_us``, ``left/exposure_end_us`` ``(T,)`` int64;
    * ``right/gray`` ``(T, H, W)`` float32 in [0, 1]: right sensor's linear value at ``t_k``;
    * ``disparity/left``, ``disparity/right`` ``(T, H, W)`` float32 pixels, NaN invalid;
    * attributes: ``format``, ``format_version``, ``sequence``, ``family``, ``seed``, the rig
      (``height``, ``width``, ``focal_px``, ``baseline_m``, ``cx``, ``cy``), the photometry
      (``left_gain``, ``left_gamma``, ``right_gain``), ``max_speed_px_s``,
      ``right_subframes`` and ``config`` (JSON).
    """
    from evstereo.events.io.dsec import write_dsec_events

    rig = config.make_rig()
    options = _array_options(config.compression)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        write_dsec_events(
            f,
            sequence.events,
            t_offset_us=0,
            compression=None if config.compression == "none" else config.compression,
        )
        f.create_dataset("frame_t_us", data=sequence.frame_t_us.astype(np.int64))
        left = f.create_group("left")
        for name in ("sharp", "blurred"):
            values = getattr(sequence, f"left_{name}")
            left.create_dataset(name, data=_to_uint8(values), **options)
        left.create_dataset("exposure_start_us", data=sequence.exposure_start_us)
        left.create_dataset("exposure_end_us", data=sequence.exposure_end_us)
        right = f.create_group("right")
        right.create_dataset("gray", data=sequence.right_gray.astype(np.float32), **options)
        right.create_dataset("subframe_t_us", data=sequence.right_subframe_t_us)
        disparity = f.create_group("disparity")
        disparity.create_dataset("left", data=sequence.disparity_left, **options)
        disparity.create_dataset("right", data=sequence.disparity_right, **options)
        attrs = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "sequence": int(index),
            "family": config.family,
            "seed": int(config.seed),
            **rig.to_dict(),
            **dataclasses.asdict(config.photometry),
            "max_speed_px_s": float(sequence.max_speed_px_s),
            "right_subframes": len(sequence.right_subframe_t_us),
            "config": json.dumps(to_dict(config)),
        }
        for key, value in attrs.items():
            f.attrs[key] = value
    return Path(path)


def _to_uint8(values: np.ndarray) -> np.ndarray:
    return np.round(np.clip(values, 0.0, 1.0) * 255.0).astype(np.uint8)


def generate_dataset(
    config: SimConfig,
    out_dir: str | Path,
    *,
    sequences: int | None = None,
    seed: int | None = None,
    workers: int = 1,
) -> Path:
    """Generate ``config``'s sequences into ``out_dir`` and write ``index.json``.

    Writes ``seq_00000.h5``, ... (see :func:`write_sequence`), a preview PNG per sequence when
    ``config.preview`` (``seq_00000.png``: left frame | event image | disparity), and
    ``index.json`` with the resolved config, the seed, per-sequence facts and totals. A
    sequence depends only on the config, the seed and its index, so the files are the same
    whatever ``workers``.

    Args:
        config: the data set.
        out_dir: output folder (created).
        sequences: overrides ``config.sequences``.
        seed: overrides ``config.seed``.
        workers: processes generating sequences side by side (each started fresh, its event
            simulator on its share of the cores).

    Returns:
        the path of ``index.json``.

    Raises:
        ConfigError: ``workers`` below 1.
    """
    import os
    import time

    from evstereo.progress import track

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be a positive count, got {workers!r}")
    changes = {}
    if sequences is not None:
        changes["sequences"] = int(sequences)
    if seed is not None:
        changes["seed"] = int(seed)
    config = dataclasses.replace(config, **changes)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    start = time.perf_counter()
    indices = range(config.sequences)
    label = f"simulating {config.name}"
    workers = min(workers, max(1, config.sequences))
    if workers == 1:
        entries = [_generate_one(config, i, out) for i in track(indices, label)]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        from evstereo.sim.threaded import available_cores

        threads = max(1, available_cores() // workers)
        # spawn, not fork: the parent may hold threads (torch, the simulator's pool)
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=context) as pool:
            futures = {pool.submit(_generate_one, config, i, out, threads): i for i in indices}
            done = {
                futures[f]: f.result() for f in track(as_completed(futures), label, len(futures))
            }
        entries = [done[i] for i in indices]
    index = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "config": to_dict(config),
        "seed": config.seed,
        "sequences": entries,
        "counts": {
            "sequences": len(entries),
            "frames": sum(e["frames"] for e in entries),
            "events": sum(e["events"] for e in entries),
        },
        "timing": {  # the only part of the index that differs between identical runs
            "seconds": round(time.perf_counter() - start, 2),
            "cpu_count": os.cpu_count(),
            "workers": workers,
        },
    }
    return write_text_atomic(out / "index.json", json.dumps(index, indent=2) + "\n")


def _generate_one(config: SimConfig, index: int, out: Path, threads: int | None = None) -> dict:
    """Sequence ``index``: simulated, written (with its preview), and its ``index.json``
    entry."""
    import time

    t_seq = time.perf_counter()
    sequence = simulate_sequence(config, index, threads=threads)
    name = f"seq_{index:05d}"
    write_sequence(out / f"{name}.h5", sequence, config, index)
    if config.preview:
        write_preview(out / f"{name}.png", sequence, frame=len(sequence.frame_t_us) - 1)
    finite = sequence.disparity_left[np.isfinite(sequence.disparity_left)]
    return {
        "file": f"{name}.h5",
        "frames": int(len(sequence.frame_t_us)),
        "events": int(len(sequence.events)),
        "right_subframes": int(len(sequence.right_subframe_t_us)),
        "max_speed_px_s": round(float(sequence.max_speed_px_s), 3),
        "disparity_min_px": round(float(finite.min()), 3) if finite.size else None,
        "disparity_max_px": round(float(finite.max()), 3) if finite.size else None,
        "seconds": round(time.perf_counter() - t_seq, 3),
    }


def timing_table(index_paths: list[str | Path]) -> str:
    """A Markdown table of generation times from ``index.json`` files (for the docs).

    Columns: data set, size, sequences, frames, events, total seconds, seconds per sequence.
    """
    lines = [
        "| data set | H x W | sequences | frames | events | seconds | s / sequence |",
        "|---|---|---|---|---|---|---|",
    ]
    for path in index_paths:
        index = json.loads(Path(path).read_text(encoding="utf-8"))
        config = index["config"]
        rig = StereoRig.preset(config["rig"])
        height, width = config.get("height") or rig.height, config.get("width") or rig.width
        counts, seconds = index["counts"], index["timing"]["seconds"]
        per = seconds / max(counts["sequences"], 1)
        lines.append(
            f"| {config['name']} | {height} x {width} | {counts['sequences']} | "
            f"{counts['frames']} | {counts['events']} | {seconds:.1f} | {per:.2f} |"
        )
    return "\n".join(lines)


def preview_image(sequence: Sequence, frame: int = -1) -> np.ndarray:
    """A ``(H, 3 W, 3)`` uint8 RGB strip: left frame | right events before it | D^l.

    The events are those of the 50 ms before the frame (``evstereo.viz.render_events``: red
    ON, blue OFF on white); the disparity is ``evstereo.viz.colorize_disparity`` (magma, black
    where NaN).
    """
    from evstereo.viz import colorize_disparity, render_events

    frame = int(frame) % len(sequence.frame_t_us)
    t_us = int(sequence.frame_t_us[frame])
    window = sequence.events.window(max(0, t_us - 50_000), t_us)
    left = _to_uint8(sequence.left_sharp[frame])
    events_rgb = render_events(window)
    disparity_rgb = colorize_disparity(sequence.disparity_left[frame])
    return np.concatenate([left, events_rgb, disparity_rgb], axis=1)


def write_preview(path: str | Path, sequence: Sequence, frame: int = -1) -> Path:
    """Write :func:`preview_image` as a PNG (atomically, ``evstereo.viz.save_png``)."""
    from evstereo.viz import save_png

    return save_png(path, preview_image(sequence, frame))
