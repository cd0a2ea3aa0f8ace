"""Stereo Blur (DAVANet, Zhou et al., CVPR 2019) converted to evstereo's synthetic sequence files.

Published layout, one folder per sequence (``<src>/<seq>/``), frames named alike in every
folder (``00000.png``, ...):

- ``image_left/``, ``image_right/``: sharp RGB frames (8-bit PNG, 1280 x 720, ZED camera);
- ``image_left_blur_ga/``, ``image_right_blur_ga/``: their synthetically blurred versions;
- ``disparity_left/``, ``disparity_right/``: disparity in pixels, **OpenEXR** float
  (``.exr``) in the release; 16-bit PNGs (value / 256, 0 invalid) are read as well;
- ``mask_left/``, ``mask_right/`` where present: copied as uint8, not interpreted.

:func:`convert_stereoblur` simulates the right camera's events from ``image_right/`` with
:func:`evstereo.sim.video.events_from_video` (optical-flow upsampling where motion exceeds
``max_motion_px``, as the paper upsampled with Super SloMo before v2e), and writes each
sequence in the layout of :func:`evstereo.sim.dataset.write_sequence` plus ``index.json``, so
:class:`~evstereo.data.SyntheticStereo` reads the output. Frame ``k`` is at
``round(k * 1e6 / fps)`` µs (60 fps by default, the ZED's rate); ``right/gray`` is the right
sharp frame's linear luminance, which the simulator saw. The rig (focal length, baseline) is
not published with the data: those attributes are NaN.

OpenEXR: OpenCV reads ``.exr`` only when ``OPENCV_IO_ENABLE_OPENEXR=1`` is set before ``cv2``
is first imported (and only in builds with OpenEXR; the opencv-python 5 wheels have none).
:func:`read_disparity` sets the variable when cv2 is not imported yet, tries OpenCV, then the
``OpenEXR`` package (``pip install openexr``).
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from evstereo.errors import FormatError, MissingDependencyError

FOLDERS = {
    "left_sharp": "image_left",
    "right_sharp": "image_right",
    "left_blurred": "image_left_blur_ga",
    "right_blurred": "image_right_blur_ga",
    "disparity_left": "disparity_left",
    "disparity_right": "disparity_right",
}
MASK_FOLDERS = ("mask_left", "mask_right")
DEFAULT_FPS = 60.0
FORMAT_VERSION = 1


def _read_exr(path: Path) -> np.ndarray:
    if "cv2" not in sys.modules:
        os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    import cv2

    try:
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    except cv2.error:
        image = None
    if image is None:
        try:
            import OpenEXR
        except ImportError as exc:
            raise MissingDependencyError(
                f"cannot read {path}: this OpenCV has no OpenEXR support and the OpenEXR "
                "package is missing (pip install 'openexr>=3.2')"
            ) from exc
        try:
            with OpenEXR.File(str(path)) as exr:
                channels = exr.channels()
                key = next(k for k in ("Y", "R", "RGB", "RGBA", *channels) if k in channels)
                image = np.asarray(channels[key].pixels)
        except (OSError, RuntimeError, StopIteration) as exc:
            raise FormatError(f"cannot read {path} as OpenEXR: {exc}") from exc
    return image


def read_disparity(path: str | Path) -> np.ndarray:
    """A Stereo Blur disparity map (``.exr`` float, or 16-bit ``.png`` value / 256).

    Returns:
        ``(H, W)`` float32 pixels, NaN where not finite, not positive, or 0 in a PNG. The first
        channel of a multi-channel file is used.

    Raises:
        FormatError: unreadable; MissingDependencyError: ``.exr`` without a reader.
    """
    path = Path(path)
    if path.suffix.lower() == ".exr":
        values = np.asarray(_read_exr(path), np.float32)
    else:
        from evstereo.viz.images import read_disparity_png

        return read_disparity_png(path)
    if values.ndim == 3:
        values = values[..., 0]
    return np.where(np.isfinite(values) & (values > 0), values, np.nan).astype(np.float32)


def _frames(seq: Path, folder: str, suffixes: tuple[str, ...]) -> list[Path]:
    path = seq / folder
    if not path.is_dir():
        raise FormatError(f"Stereo Blur sequence {seq} has no {folder}/ folder")
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in suffixes)
    if not files:
        raise FormatError(f"{path} holds no {'/'.join(suffixes)} files")
    return files


def list_sequences(src: str | Path) -> list[str]:
    """Names of the sequence folders of ``src`` (those with an ``image_right/`` folder)."""
    src = Path(src)
    if not src.is_dir():
        raise FormatError(f"Stereo Blur folder {src} does not exist")
    names = sorted(p.name for p in src.iterdir() if (p / "image_right").is_dir())
    if not names:
        raise FormatError(f"{src} holds no Stereo Blur sequence (folders with image_right/)")
    return names


def _rgb(path: Path) -> np.ndarray:
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise FormatError(f"cannot read {path} as an image")
    return np.ascontiguousarray(image[..., ::-1])


def _to_non_negative(disparity: np.ndarray) -> tuple[np.ndarray, bool]:
    finite = disparity[np.isfinite(disparity)]
    if finite.size and np.median(finite) < 0:
        return -disparity, True
    return disparity, False


def convert_sequence(
    seq: Path,
    out_path: Path,
    *,
    index: int,
    preset: str = "clean",
    seed: int = 0,
    fps: float | None = None,
    max_motion_px: float = 0.5,
) -> dict:
    """Convert one sequence folder to one HDF5 file; returns its ``index.json`` entry."""
    import time

    import h5py

    from evstereo.events.io.dsec import write_dsec_events
    from evstereo.fileio import atomic_path
    from evstereo.sim.dataset import FORMAT_NAME
    from evstereo.sim.video import events_from_video, to_linear_luminance

    start = time.perf_counter()
    fps = DEFAULT_FPS if fps is None else float(fps)
    files = {key: _frames(seq, f, (".png", ".exr")) for key, f in FOLDERS.items()}
    counts = {key: len(v) for key, v in files.items()}
    if len(set(counts.values())) != 1:
        raise FormatError(f"{seq}: folders hold different frame counts {counts}")
    T = counts["right_sharp"]
    events_seed = int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])
    motion = max_motion_px if max_motion_px > 0 else math.inf
    events = events_from_video(seq / "image_right", preset, motion, fps=fps, seed=events_seed)
    frame_t = np.round(np.arange(T) * (1e6 / fps)).astype(np.int64)
    first = _rgb(files["left_sharp"][0])
    H, W = first.shape[:2]
    if events.sensor_size != (H, W):
        raise FormatError(f"{seq}: right frames are {events.sensor_size}, left {(H, W)}")
    interval = int(round(1e6 / fps))
    negated = {"left": False, "right": False}
    options = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
    masks = [m for m in MASK_FOLDERS if (seq / m).is_dir()]
    with atomic_path(out_path) as tmp, h5py.File(tmp, "w") as f:
        write_dsec_events(f, events, t_offset_us=0, compression="gzip")
        f.create_dataset("frame_t_us", data=frame_t)
        data = {
            "left/sharp": f.create_dataset("left/sharp", (T, H, W, 3), np.uint8, **options),
            "left/blurred": f.create_dataset("left/blurred", (T, H, W, 3), np.uint8, **options),
            "right/gray": f.create_dataset("right/gray", (T, H, W), np.float32, **options),
            "disparity/left": f.create_dataset("disparity/left", (T, H, W), np.float32, **options),
            "disparity/right": f.create_dataset(
                "disparity/right", (T, H, W), np.float32, **options
            ),
        }
        mask_sets = {
            m: f.create_dataset(f"mask/{m.split('_')[1]}", (T, H, W), np.uint8, **options)
            for m in masks
        }
        import cv2

        for k in range(T):
            data["left/sharp"][k] = _rgb(files["left_sharp"][k])
            data["left/blurred"][k] = _rgb(files["left_blurred"][k])
            raw = cv2.imread(str(files["right_sharp"][k]), cv2.IMREAD_UNCHANGED)
            data["right/gray"][k] = to_linear_luminance(raw)
            for side in ("left", "right"):
                disparity, flipped = _to_non_negative(read_disparity(files[f"disparity_{side}"][k]))
                negated[side] |= flipped
                if disparity.shape != (H, W):
                    raise FormatError(f"{files[f'disparity_{side}'][k]}: {disparity.shape}")
                data[f"disparity/{side}"][k] = disparity
            for m, dset in mask_sets.items():
                mask = cv2.imread(str(sorted((seq / m).glob("*.png"))[k]), cv2.IMREAD_GRAYSCALE)
                dset[k] = mask
        f.create_dataset("left/exposure_start_us", data=frame_t - interval // 2)
        f.create_dataset("left/exposure_end_us", data=frame_t - interval // 2 + interval)
        f.create_dataset("right/subframe_t_us", data=frame_t)
        attrs = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "sequence": int(index),
            "family": "stereoblur",
            "source": seq.name,
            "seed": int(seed),
            "height": H,
            "width": W,
            "focal_px": math.nan,
            "baseline_m": math.nan,
            "cx": (W - 1) / 2.0,
            "cy": (H - 1) / 2.0,
            "fps": fps,
            "event_preset": preset,
            "max_motion_px": float(max_motion_px),
            "disparity_left_negated": negated["left"],
            "disparity_right_negated": negated["right"],
        }
        for key, value in attrs.items():
            f.attrs[key] = value
    finite = np.zeros(0)
    with h5py.File(out_path, "r") as f:
        d = f["disparity/left"][-1]
        finite = d[np.isfinite(d)]
    return {
        "file": out_path.name,
        "source": seq.name,
        "frames": T,
        "events": len(events),
        "disparity_min_px": round(float(finite.min()), 3) if finite.size else None,
        "disparity_max_px": round(float(finite.max()), 3) if finite.size else None,
        "seconds": round(time.perf_counter() - start, 3),
    }


def convert_stereoblur(
    src: str | Path,
    dst: str | Path,
    *,
    preset: str = "clean",
    seed: int = 0,
    fps: float | None = None,
    max_motion_px: float = 0.5,
    sequences: Sequence[str] | None = None,
) -> Path:
    """Convert Stereo Blur sequences of ``src`` into ``dst`` (``seq_00000.h5``, ... and
    ``index.json``), readable by :class:`~evstereo.data.SyntheticStereo`.

    Args:
        preset: event simulator preset (``clean``, ``noisy``, ``v2e_default``).
        seed: master seed; sequence ``i`` simulates with ``SeedSequence([seed, i])``.
        fps: frame rate of the source frames (default 60, the ZED's).
        max_motion_px: insert flow-interpolated frames where motion exceeds this; 0 disables.
        sequences: names of the sequences to convert (default all, sorted).

    Returns:
        the path of ``index.json``.
    """
    from evstereo.fileio import write_text_atomic
    from evstereo.progress import track
    from evstereo.sim.dataset import FORMAT_NAME

    src, dst = Path(src), Path(dst)
    names = list_sequences(src) if sequences is None else [str(s) for s in sequences]
    missing = [n for n in names if not (src / n).is_dir()]
    if missing:
        raise FormatError(f"Stereo Blur sequences {missing} are not in {src}")
    dst.mkdir(parents=True, exist_ok=True)
    entries = []
    for i, name in enumerate(track(names, f"converting {src.name}")):
        entries.append(
            convert_sequence(
                src / name,
                dst / f"seq_{i:05d}.h5",
                index=i,
                preset=preset,
                seed=seed,
                fps=fps,
                max_motion_px=max_motion_px,
            )
        )
    config = {
        "name": f"stereoblur-{src.name}",
        "source": str(src),
        "preset": preset,
        "fps": DEFAULT_FPS if fps is None else float(fps),
        "max_motion_px": float(max_motion_px),
        "sequences": names,
    }
    index = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "config": config,
        "seed": int(seed),
        "sequences": entries,
        "counts": {
            "sequences": len(entries),
            "frames": sum(e["frames"] for e in entries),
            "events": sum(e["events"] for e in entries),
        },
    }
    return write_text_atomic(dst / "index.json", json.dumps(index, indent=2) + "\n")
