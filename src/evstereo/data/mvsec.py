"""MVSEC stereo sequences as a torch Dataset (the sample dict of
:class:`~evstereo.data.SyntheticStereo`), with the DDES splits.

Files read, for a sequence such as ``indoor_flying1`` (in ``root`` or ``root/indoor_flying``):

- ``{seq}_data.hdf5``: ``davis/{left,right}/events`` ``(E, 4)`` float64 rows
  ``[x, y, t seconds, p ±1]``; ``davis/{left,right}/image_raw`` ``(N, 260, 346)`` uint8 APS
  frames with ``image_raw_ts`` ``(N,)`` seconds.
- ``{seq}_gt.hdf5``: ``davis/left/depth_image_rect`` ``(M, 260, 346)`` float32 metres (NaN
  where unknown) with ``depth_image_rect_ts`` ``(M,)`` seconds, on the *rectified* left view.

A sample is one depth frame ``k`` at ``t_us``: ``left`` = the intensity camera's APS frame
nearest in time (gray, repeated to 3 channels; ``left_blurred`` is the same real frame),
``right_events`` = the event camera's events of ``[t_us - window, t_us)``, and
``disparity_left = fx·b / depth`` (fx·b per scene: :data:`FX_B`), NaN where the depth is
unknown or the disparity exceeds ``max_disparity`` (37 px, as DDES). MVSEC has no right-view
depth: ``disparity_right`` and ``right_gray`` are absent.

Rectification: the ground truth is on the rectified left view, the APS frames and events are
raw (distorted). Pass ``rectify_maps`` = the folder of MVSEC's ``{scene}_{camera}_x_map.txt``
and ``_y_map.txt`` (raw pixel -> rectified position, from the calibration zips) to move the
events (forward map) and the image (the map inverted by linear interpolation) onto the
rectified grid; without them the pixels of image, events and ground truth are only roughly
aligned (the lens distortion of the DAVIS 346 is small in the centre, not at the border).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from evstereo.errors import ConfigError, FormatError
from evstereo.events import Events

HEIGHT, WIDTH = 260, 346
FX_B = {"indoor_flying": 19.941772, "outdoor_night": 19.651191, "outdoor_day": 19.635287}
"""Rectified focal length times baseline (pixels · metres) of each MVSEC scene."""
MAX_DISPARITY = 37.0

_TEST_FRAMES = {
    "indoor_flying1": range(140, 1201),
    "indoor_flying2": range(120, 1421),
    "indoor_flying3": range(73, 1616),
}
_SPLITS = {
    1: (("indoor_flying2", "indoor_flying3"), "indoor_flying1"),
    2: (("indoor_flying1", "indoor_flying3"), "indoor_flying2"),
    3: (("indoor_flying1", "indoor_flying2"), "indoor_flying3"),
}


def mvsec_split(split: int, part: str) -> dict[str, range | None]:
    """The DDES split ``split`` (1 or 3; 2 by symmetry) as ``{sequence: depth frames}``.

    Test frames are the published ranges (indoor_flying1 140-1200, 2 120-1420, 3 73-1615,
    inclusive); training sequences use all their frames (``None``).

    Raises:
        ConfigError: an unknown split or part.

    Examples:
        >>> mvsec_split(1, "test")
        {'indoor_flying1': range(140, 1201)}
    """
    if split not in _SPLITS:
        raise ConfigError(f"MVSEC split must be one of {sorted(_SPLITS)}, got {split!r}")
    train, test = _SPLITS[split]
    if part == "train":
        return {name: None for name in train}
    if part == "test":
        return {test: _TEST_FRAMES[test]}
    raise ConfigError(f"part must be 'train' or 'test', got {part!r}")


def scene_of(sequence: str) -> str:
    """``indoor_flying1`` -> ``indoor_flying``."""
    return sequence.rstrip("0123456789")


def depth_to_disparity(
    depth_m: np.ndarray, fx_b: float, max_disparity: float = MAX_DISPARITY
) -> np.ndarray:
    """``fx_b / depth`` as float32, NaN where the depth is not finite or not positive, or the
    disparity is above ``max_disparity``. Shapes are kept."""
    depth = np.asarray(depth_m, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        disparity = fx_b / depth
    bad = ~np.isfinite(depth) | (depth <= 0) | ~(disparity <= max_disparity)
    return np.where(bad, np.nan, disparity).astype(np.float32)


def _find(root: Path, sequence: str, kind: str) -> Path | None:
    for folder in (root, root / scene_of(sequence)):
        path = folder / f"{sequence}_{kind}.hdf5"
        if path.is_file():
            return path
    return None


def read_rectify_maps(folder: str | Path, scene: str, camera: str) -> np.ndarray:
    """MVSEC's ``{scene}_{camera}_x_map.txt`` / ``_y_map.txt`` as a ``(260, 346, 2)`` float32
    forward map (raw pixel -> rectified ``(x, y)``).

    Raises:
        FormatError: a file is missing or not 260 x 346 numbers.
    """
    planes = []
    for axis in "xy":
        path = Path(folder) / f"{scene}_{camera}_{axis}_map.txt"
        if not path.is_file():
            raise FormatError(f"MVSEC rectification map {path} is missing")
        plane = np.loadtxt(path, dtype=np.float32, ndmin=2)
        if plane.shape != (HEIGHT, WIDTH):
            raise FormatError(f"{path} must hold {HEIGHT} x {WIDTH} numbers, got {plane.shape}")
        planes.append(plane)
    return np.stack(planes, -1)


def invert_forward_map(xy: np.ndarray) -> np.ndarray:
    """Backward map ``(H, W, 2)`` float32 (rectified pixel -> raw position, NaN outside) of a
    forward map ``(H, W, 2)`` on a grid of the same size, by linear interpolation."""
    from scipy.interpolate import LinearNDInterpolator

    H, W = xy.shape[:2]
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    raw = np.stack([xs.ravel(), ys.ravel()], 1)
    interpolate = LinearNDInterpolator(xy.reshape(-1, 2).astype(np.float64), raw)
    return interpolate(xs, ys).astype(np.float32)


@dataclass
class _Seq:
    name: str
    data: Path
    frames: np.ndarray  # depth (or image) indices used
    sample_t: np.ndarray  # (M,) µs of every depth frame (or image)
    image_t: np.ndarray  # (N,) µs of the intensity camera's frames
    fx_b: float
    event_map: Any = None
    image_map: np.ndarray | None = None
    gt: Path | None = None
    event_t: np.ndarray | None = field(default=None, repr=False)


class MVSEC(Dataset):
    """MVSEC depth frames as intensity-event stereo samples (see the module docstring).

    Args:
        root: folder of ``{seq}_data.hdf5`` / ``{seq}_gt.hdf5`` (or of per-scene folders).
        sequences: names (all frames), ``{name: frames or None}`` (what :func:`mvsec_split`
            returns), or ``"train"`` / ``"test"`` together with ``split``.
        with_ground_truth: add ``disparity_left`` ``(1, H, W)`` float32, NaN invalid.
        split: DDES split number used with ``sequences="train"|"test"``.
        camera_pair: ``(intensity camera, event camera)``; ground truth needs the left camera
            as the intensity camera (the depth is on the rectified left view).
        num_bins, window_ms: voxel bins and the event window before each depth time.
        max_disparity: disparities above it are invalid (NaN).
        rectify_maps: folder of MVSEC's x/y rectification maps (see the module docstring).

    Raises:
        FormatError: missing files or keys; ConfigError: bad options.
    """

    def __init__(
        self,
        root: str | Path,
        sequences: str | Sequence[str] | Mapping[str, Sequence[int] | None],
        *,
        with_ground_truth: bool = True,
        split: int | None = None,
        camera_pair: tuple[str, str] = ("left", "right"),
        num_bins: int = 5,
        window_ms: float = 50.0,
        normalize_voxel: bool = True,
        max_disparity: float = MAX_DISPARITY,
        rectify_maps: str | Path | None = None,
    ) -> None:
        intensity, event = tuple(camera_pair)
        if {intensity, event} - {"left", "right"}:
            raise ConfigError(f"camera_pair must name 'left'/'right' cameras, got {camera_pair}")
        if with_ground_truth and intensity != "left":
            raise ConfigError(
                "MVSEC's depth is on the rectified left view: ground truth needs "
                f"camera_pair=('left', ...), got {camera_pair}"
            )
        if num_bins < 1 or window_ms <= 0:
            raise ConfigError(
                f"num_bins >= 1 and window_ms > 0 needed, got {num_bins}, {window_ms}"
            )
        if isinstance(sequences, str):
            if split is None:
                raise ConfigError(f"sequences={sequences!r} needs split=1, 2 or 3")
            sequences = mvsec_split(split, sequences)
        chosen = dict(sequences) if isinstance(sequences, Mapping) else dict.fromkeys(sequences)
        self.root, self.camera_pair = Path(root), (intensity, event)
        self.with_ground_truth, self.num_bins = bool(with_ground_truth), int(num_bins)
        self.window_us, self.normalize_voxel = round(float(window_ms) * 1e3), bool(normalize_voxel)
        self.max_disparity, self.rectify_maps = float(max_disparity), rectify_maps
        self.sequences = [self._open(name, frames) for name, frames in chosen.items()]
        self.samples = [(s, int(k)) for s, seq in enumerate(self.sequences) for k in seq.frames]

    def _open(self, name: str, frames: Sequence[int] | None) -> _Seq:
        import h5py

        scene = scene_of(name)
        if scene not in FX_B:
            raise ConfigError(f"unknown MVSEC scene {scene!r} of {name!r}; known: {list(FX_B)}")
        data, gt = _find(self.root, name, "data"), _find(self.root, name, "gt")
        if data is None:
            raise FormatError(f"{name}_data.hdf5 is not in {self.root} or {self.root / scene}")
        if gt is None and self.with_ground_truth:
            raise FormatError(f"{name}_gt.hdf5 is not in {self.root} or {self.root / scene}")
        intensity, event = self.camera_pair
        try:
            with h5py.File(data, "r") as f:
                image_t = _us(f[f"davis/{intensity}/image_raw_ts"][()])
                event_t = _us(f[f"davis/{event}/events"][:, 2])
            if gt is not None:
                with h5py.File(gt, "r") as f:
                    sample_t = _us(f["davis/left/depth_image_rect_ts"][()])
            else:
                sample_t = image_t
        except KeyError as exc:
            raise FormatError(f"{data if gt is None else gt} misses an MVSEC key: {exc}") from exc
        except OSError as exc:
            raise FormatError(f"cannot read the MVSEC files of {name}: {exc}") from exc
        picked = np.arange(len(sample_t)) if frames is None else np.asarray(list(frames), int)
        picked = picked[(picked >= 0) & (picked < len(sample_t))]
        if len(event_t):
            t = sample_t[picked]
            picked = picked[(t - self.window_us >= event_t[0]) & (t <= event_t[-1] + 1)]
        seq = _Seq(name, data, picked, sample_t, image_t, FX_B[scene], gt=gt, event_t=event_t)
        if self.rectify_maps is not None:
            from evstereo.rig.rectify import ForwardMap

            seq.event_map = ForwardMap(
                read_rectify_maps(self.rectify_maps, scene, event), HEIGHT, WIDTH
            )
            seq.image_map = invert_forward_map(
                read_rectify_maps(self.rectify_maps, scene, intensity)
            )
        return seq

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, item: int) -> dict[str, Any]:
        import cv2
        import h5py

        from evstereo.events.representations import to_voxel_grid
        from evstereo.rig.rectify import rectify_events

        s, k = self.samples[item]
        seq = self.sequences[s]
        t_us = int(seq.sample_t[k])
        t0 = t_us - self.window_us
        intensity, event = self.camera_pair
        i = int(np.argmin(np.abs(seq.image_t - t_us)))
        lo, hi = np.searchsorted(seq.event_t, [t0, t_us], side="left")
        with h5py.File(seq.data, "r") as f:
            image = np.asarray(f[f"davis/{intensity}/image_raw"][i], np.float32) / 255.0
            rows = np.asarray(f[f"davis/{event}/events"][lo:hi])
        events = Events(
            x=rows[:, 0], y=rows[:, 1], t=seq.event_t[lo:hi], p=rows[:, 3], height=HEIGHT,
            width=WIDTH,
        )  # fmt: skip
        rectified = None
        if seq.event_map is not None:
            rectified = rectify_events(events, seq.event_map, subpixel=True)
            events = rectified.to_events()
        if seq.image_map is not None:
            m = np.nan_to_num(seq.image_map, nan=-1.0)
            image = cv2.remap(image, m[..., 0], m[..., 1], cv2.INTER_LINEAR, borderValue=0)
        left = torch.from_numpy(np.repeat(image[None], 3, axis=0))
        if (
            rectified is not None
        ):  # sub-pixel positions: no empty lines where rectification magnifies
            voxel = rectified.to_voxel_grid(
                self.num_bins, self.normalize_voxel, t0, t_us, allow_empty=True
            )
        else:
            voxel = to_voxel_grid(
                events, self.num_bins, self.normalize_voxel, t0, t_us, allow_empty=True
            )
        sample: dict[str, Any] = {
            "left": left,
            "left_blurred": left.clone(),
            "right_events": events,
            "right_voxel": torch.from_numpy(np.ascontiguousarray(voxel, np.float32)),
        }
        if self.with_ground_truth:
            with h5py.File(seq.gt, "r") as f:
                depth = f["davis/left/depth_image_rect"][k]
            disparity = depth_to_disparity(depth, seq.fx_b, self.max_disparity)
            sample["disparity_left"] = torch.from_numpy(disparity[None])
        sample["t_us"] = t_us
        sample["sequence"] = seq.name
        sample["frame_index"] = k
        return sample


def _us(seconds: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(seconds, np.float64) * 1e6).astype(np.int64)
