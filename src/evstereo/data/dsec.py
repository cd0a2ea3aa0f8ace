"""DSEC sequences as a torch Dataset (the sample dict of :class:`~evstereo.data.SyntheticStereo`).

Layout read, per sequence ``<root>/<seq>/``::

    events/{left,right}/events.h5       DSEC events (evstereo.events.io.DsecEventsFile)
    events/{left,right}/rectify_map.h5  forward map raw event pixel -> camRect0 / camRect3
    images/{left,right}/rectified/*.png published rectified RGB frames (camRect1 / camRect2)
    images/timestamps.txt               one time per image, microseconds (event clock)
    disparity/event/*.png               D on camRect0, pair cam0-cam3 (train only)
    disparity/image/*.png               D on camRect1, pair cam1-cam2 (train only)
    disparity/timestamps.txt            one time per disparity map
    calibration/cam_to_cam.yaml         intrinsics cam0-3, camRect0-3, T_10, T_21, T_32, R_rect0-3

Pairings (``left=``):

- ``"images"`` (the intensity-event pair of this project): cam1, the left RGB camera, with cam3,
  the right event camera. DSEC rectifies no such pair, so :func:`intensity_event_geometry`
  builds one with :func:`evstereo.rig.rectify_pair` from ``cam_to_cam.yaml``: the published
  left image (camRect1: pinhole, rotated by ``R_rect1`` from cam1) is resampled onto it, and the
  right events go through DSEC's ``rectify_map.h5`` (raw cam3 -> camRect3) and then the pure
  rotation camRect3 -> new right view. Ground truth: ``disparity/image`` (cam1-cam2) gives depth
  on camRect1; camRect1 and the new left view share cam1's optical centre, so the depth moves
  to the new grid without parallax and ``D = f B_13 / Z`` is exact up to rounding each point to
  its nearest pixel (:func:`transfer_image_disparity`). ``disparity_right`` (on the cam3 view,
  another optical centre) would need a forward warp with holes and occlusions: it is absent,
  and so is ``right_gray`` (an event camera has no frames).
- ``"events"``: DSEC's own rectified event pair cam0-cam3 on camRect0/camRect3 through both
  ``rectify_map.h5``; ``disparity/event`` is exact there. The sample has ``left_events`` and
  ``left_voxel`` in place of ``left`` and ``left_blurred``.

``left_blurred`` of the images pairing is the same real frame as ``left`` (a real camera gives
one frame, with whatever blur its exposure had). With ground truth, samples are the disparity
times (10 Hz) with the nearest image; without, every image time (20 Hz) whose event window
lies inside the recording.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from evstereo.errors import CalibrationError, ConfigError, FormatError
from evstereo.events import Events
from evstereo.rig.calibration import CameraModel, StereoPair, make_transform
from evstereo.rig.rectify import (
    ForwardMap,
    RectifiedEvents,
    StereoRectification,
    image_backward_map,
    read_dsec_rectify_map,
    rectify_events,
    rectify_pair,
)

PAIRINGS = ("images", "events")
MATCH_TOLERANCE_US = 5_000
"""Largest gap between a disparity time and the image used with it."""

TRAIN_SEQUENCES = (
    *(f"interlaken_00_{s}" for s in "cdefg"),
    "thun_00_a",
    *(f"zurich_city_00_{s}" for s in "ab"),
    *(f"zurich_city_01_{s}" for s in "abcdef"),
    *(f"zurich_city_02_{s}" for s in "abcde"),
    "zurich_city_03_a",
    *(f"zurich_city_04_{s}" for s in "abcdef"),
    *(f"zurich_city_05_{s}" for s in "ab"),
    "zurich_city_06_a",
    "zurich_city_07_a",
    "zurich_city_08_a",
    *(f"zurich_city_09_{s}" for s in "abcde"),
    *(f"zurich_city_10_{s}" for s in "ab"),
    *(f"zurich_city_11_{s}" for s in "abc"),
)
"""The 41 DSEC training sequences (with disparity)."""
TEST_SEQUENCES = (
    "interlaken_00_a",
    "interlaken_00_b",
    "interlaken_01_a",
    "thun_01_a",
    "thun_01_b",
    "zurich_city_12_a",
    "zurich_city_13_a",
    "zurich_city_13_b",
    "zurich_city_14_a",
    "zurich_city_14_b",
    "zurich_city_14_c",
    "zurich_city_15_a",
)
"""The 12 DSEC test sequences (no public disparity)."""


# --- geometry --------------------------------------------------------------------------------


@dataclass(frozen=True)
class RectifiedView:
    """One ``camRectN`` entry of ``cam_to_cam.yaml``: ``K`` (3, 3), ``R`` (3, 3) from the raw
    camera frame to the rectified one (``R_rectN``), ``height`` x ``width``."""

    K: np.ndarray
    R: np.ndarray
    height: int
    width: int


def read_rectified_views(path: str | Path) -> dict[str, RectifiedView]:
    """The ``camRectN`` views of a DSEC ``cam_to_cam.yaml`` (``{"cam1": RectifiedView, ...}``).

    Raises:
        CalibrationError: the file lacks ``intrinsics.camRectN`` or ``extrinsics.R_rectN``.
    """
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise CalibrationError(f"cannot read the DSEC calibration {path}: {exc}") from exc
    views = {}
    for n in range(4):
        try:
            entry = data["intrinsics"][f"camRect{n}"]
            fx, fy, cx, cy = (float(v) for v in entry["camera_matrix"])
            width, height = (int(v) for v in entry["resolution"])
            R = np.asarray(data["extrinsics"][f"R_rect{n}"], dtype=np.float64).reshape(3, 3)
        except (KeyError, TypeError, ValueError) as exc:
            raise CalibrationError(
                f"{path}: intrinsics.camRect{n} (camera_matrix, resolution) and "
                f"extrinsics.R_rect{n} are needed, reading them failed at {exc!r}"
            ) from exc
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        views[f"cam{n}"] = RectifiedView(K, R, height, width)
    return views


@dataclass(frozen=True, eq=False)
class IntensityEventGeometry:
    """The rectified cam1-cam3 pair built on DSEC's published files.

    Attributes:
        rectification: left = the published camRect1 view (a distortion-free camera),
            right = raw cam3; both rectified views ``H`` x ``W`` with focal ``K[0, 0]``.
        image_map: ``(H, W, 2)`` float32 backward map into the published left image.
        event_map: forward map raw cam3 pixel -> rectified right position.
        rect1: the camRect1 view; ``baseline_12``: |cam1 -> cam2|, metres (disparity/image).
    """

    rectification: StereoRectification
    image_map: np.ndarray
    event_map: ForwardMap
    rect1: RectifiedView
    baseline_12: float


def intensity_event_geometry(
    calibration: str | Path,
    rectify_map: np.ndarray | None = None,
    *,
    size: tuple[int, int] | None = None,
) -> IntensityEventGeometry:
    """Rectify DSEC's left RGB (as published, camRect1) with its right event camera (cam3).

    Args:
        calibration: ``calibration/cam_to_cam.yaml``.
        rectify_map: ``(h, w, 2)`` DSEC ``events/right/rectify_map.h5`` (raw cam3 -> camRect3);
            None computes the forward map from the calibration instead.
        size: ``(H, W)`` of the rectified pair; default cam3's size (480 x 640).
    """
    from evstereo.rig import read_dsec
    from evstereo.rig.rectify import event_forward_map

    rig = read_dsec(calibration)
    views = read_rectified_views(calibration)
    rect1, rect3 = views["cam1"], views["cam3"]
    left = CameraModel("camRect1", rect1.width, rect1.height, rect1.K, "radtan", np.zeros(4))
    T_31 = rig.transform("cam3", "cam1")
    T_3_rect1 = T_31 @ make_transform(rect1.R.T, np.zeros(3))  # camRect1 -> cam1 -> cam3
    pair = StereoPair(left, rig.camera("cam3"), T_3_rect1[:3, :3], T_3_rect1[:3, 3])
    rect = rectify_pair(pair, size=size)
    if rectify_map is None:
        event_map = event_forward_map(rect, "right")
    else:
        xy = np.asarray(rectify_map, dtype=np.float64)
        if xy.shape != (rig.camera("cam3").height, rig.camera("cam3").width, 2):
            raise FormatError(
                f"rectify_map has shape {xy.shape}, cam3 of {calibration} needs "
                f"({rig.camera('cam3').height}, {rig.camera('cam3').width}, 2)"
            )
        # camRect3 pixel -> ray in camRect3 -> cam3 frame (R_rect3^T) -> new right view (R2)
        H = rect.K @ rect.R2 @ rect3.R.T @ np.linalg.inv(rect3.K)
        event_map = ForwardMap(_apply_homography(H, xy).astype(np.float32), *rect.size)
    baseline_12 = float(np.linalg.norm(rig.transform("cam2", "cam1")[:3, 3]))
    return IntensityEventGeometry(
        rect, image_backward_map(rect, "left"), event_map, rect1, baseline_12
    )


def _apply_homography(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """``(..., 2)`` points through a 3x3 homography."""
    flat = xy.reshape(-1, 2)
    homog = np.concatenate([flat, np.ones((len(flat), 1))], 1) @ H.T
    return (homog[:, :2] / homog[:, 2:]).reshape(xy.shape)


def transfer_image_disparity(
    disparity_rect1: np.ndarray, geometry: IntensityEventGeometry
) -> np.ndarray:
    """DSEC's ``disparity/image`` map (cam1-cam2, on camRect1) as ``D^l`` of the cam1-cam3 pair.

    Each valid camRect1 pixel ``(u, v)`` with disparity ``d`` is the point ``Z r`` with
    ``r = K_1^-1 (u, v, 1)`` and ``Z = f_1 B_12 / d``; rotated into the new left view (same
    optical centre) it lands at ``K R1 r`` with depth ``Z (R1 r)_z``, so its new disparity is
    ``f B_13 / (Z (R1 r)_z)``. Points are splatted to the nearest pixel; where several meet,
    the nearest surface (largest disparity) wins.

    Args:
        disparity_rect1: ``(h1, w1)`` float disparity on camRect1, pixels, NaN invalid.

    Returns:
        ``(H, W)`` float32 disparity on the rectified cam1-cam3 left view, NaN invalid.
    """
    rect, rect1 = geometry.rectification, geometry.rect1
    d1 = np.asarray(disparity_rect1, dtype=np.float64)
    if d1.shape != (rect1.height, rect1.width):
        raise FormatError(
            f"disparity/image maps must be {rect1.height}x{rect1.width} (camRect1), got {d1.shape}"
        )
    v, u = np.nonzero(np.isfinite(d1) & (d1 > 0))
    rays = np.linalg.inv(rect1.K) @ np.stack([u, v, np.ones_like(u)]).astype(np.float64)
    rotated = rect.R1 @ rays  # (3, E)
    z_new = rect1.K[0, 0] * geometry.baseline_12 / d1[v, u] * rotated[2]
    pix = rect.K @ (rotated / rotated[2])
    col, row = np.rint(pix[0]).astype(np.int64), np.rint(pix[1]).astype(np.int64)
    H, W = rect.size
    keep = (col >= 0) & (col < W) & (row >= 0) & (row < H) & (z_new > 0)
    d_new = rect.focal_px * rect.baseline / z_new[keep]
    out = np.full(H * W, -np.inf)
    np.maximum.at(out, row[keep] * W + col[keep], d_new)
    out[~np.isfinite(out)] = np.nan
    return out.reshape(H, W).astype(np.float32)


# --- the data set ----------------------------------------------------------------------------


def _sequence_names(root: Path, split_or_sequences: str | Sequence[str]) -> list[str]:
    present = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
    if not root.is_dir():
        raise FormatError(f"DSEC root {root} does not exist")
    if isinstance(split_or_sequences, str):
        split = split_or_sequences
        if split == "all":
            names = [n for n in present if (root / n / "events").is_dir()]
        elif split in ("train", "test"):
            known = TRAIN_SEQUENCES if split == "train" else TEST_SEQUENCES
            names = [n for n in known if n in present]
        else:
            raise ConfigError(
                f"split must be 'train', 'test', 'all' or a list of sequences, got {split!r}"
            )
        if not names:
            raise FormatError(f"no DSEC {split} sequence under {root} (it holds {present[:8]})")
        return names
    names = [str(n) for n in split_or_sequences]
    missing = [n for n in names if n not in present]
    if missing:
        raise FormatError(f"DSEC sequences {missing} are not under {root}")
    return names


def _require(path: Path, what: str) -> Path:
    if not path.exists():
        raise FormatError(f"DSEC layout: {what} {path} is missing")
    return path


def _pngs(folder: Path, what: str) -> list[Path]:
    files = sorted(_require(folder, what).glob("*.png"))
    if not files:
        raise FormatError(f"DSEC layout: {what} {folder} holds no .png")
    return files


def _timestamps(path: Path, count: int) -> np.ndarray:
    from evstereo.rig.frames import read_timestamps

    t = read_timestamps(_require(path, "timestamps"))
    if len(t) != count:
        raise FormatError(f"{path} holds {len(t)} times for {count} files")
    return t


def _read_rgb(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise FormatError(f"cannot read {path} as an image")
    return image[..., ::-1]


@dataclass
class _Seq:
    name: str
    path: Path
    image_files: list[Path]
    image_t: np.ndarray
    disparity_files: list[Path]
    disparity_t: np.ndarray
    geometry: Any
    left_map: ForwardMap | None
    right_map: ForwardMap | None


class DSEC(Dataset):
    """DSEC sequences as samples of one left time each (see the module docstring).

    Args:
        root: folder holding ``<seq>/events``, ``<seq>/images``, ...
        split_or_sequences: ``"train"`` / ``"test"`` (the official sequences present under
            ``root``), ``"all"``, or a list of sequence names.
        left: ``"images"`` (cam1 RGB with cam3 events) or ``"events"`` (cam0 with cam3 events).
        with_ground_truth: add ``disparity_left`` ``(1, H, W)`` float32 (NaN invalid).
        num_bins: voxel bins ``B``; window_ms: the event window before each sample time.
        rectify: put images and events on the rectified pair's grid; False gives the
            published images and raw event positions (no ground truth then).
        normalize_voxel: normalise the voxel's non-zero cells to mean 0, std 1.
        size: ``(H, W)`` of the cam1-cam3 rectified pair (default cam3's, 480 x 640).

    Sample keys (images pairing): ``left``, ``left_blurred`` (3, H, W), ``right_events``,
    ``right_voxel`` (B, H, W), ``disparity_left`` (1, H, W), ``t_us``, ``sequence``,
    ``frame_index`` (the left image index; for ``left="events"`` the sample-time index).

    Raises:
        FormatError: a missing file of the layout; ConfigError: a bad option.
    """

    def __init__(
        self,
        root: str | Path,
        split_or_sequences: str | Sequence[str],
        *,
        left: str = "images",
        with_ground_truth: bool = True,
        num_bins: int = 15,
        window_ms: float = 50.0,
        rectify: bool = True,
        normalize_voxel: bool = True,
        size: tuple[int, int] | None = None,
    ) -> None:
        if left not in PAIRINGS:
            raise ConfigError(f"left must be one of {list(PAIRINGS)}, got {left!r}")
        if with_ground_truth and not rectify:
            raise ConfigError(
                "DSEC ground truth lives on the rectified view: use rectify=True, or "
                "with_ground_truth=False"
            )
        if num_bins < 1 or window_ms <= 0:
            raise ConfigError(
                f"num_bins >= 1 and window_ms > 0 needed, got {num_bins}, {window_ms}"
            )
        self.root, self.left, self.rectify = Path(root), left, bool(rectify)
        self.with_ground_truth, self.num_bins = bool(with_ground_truth), int(num_bins)
        self.window_us, self.normalize_voxel = round(float(window_ms) * 1e3), bool(normalize_voxel)
        self.size = size
        self.sequences = [self._open(n) for n in _sequence_names(self.root, split_or_sequences)]
        self.samples: list[tuple[int, int, int]] = []  # (sequence, image index, disparity index)
        for s, seq in enumerate(self.sequences):
            self.samples.extend((s, i, k) for i, k in self._sample_indices(seq))

    def _open(self, name: str) -> _Seq:
        from evstereo.rig.frames import read_timestamps

        path = self.root / name
        ev = path / "events"
        images: list[Path] = []
        t_images = np.zeros(0, np.int64)
        if self.left == "images":
            images = _pngs(path / "images" / "left" / "rectified", "left images")
            t_images = _timestamps(path / "images" / "timestamps.txt", len(images))
        disp_files: list[Path] = []
        t_disp = np.zeros(0, np.int64)
        if self.with_ground_truth:
            kind = "image" if self.left == "images" else "event"
            disp_files = _pngs(path / "disparity" / kind, f"disparity/{kind}")
            t_disp = _timestamps(path / "disparity" / "timestamps.txt", len(disp_files))
        elif self.left == "events":  # sample times: the disparity times, else the image times
            stamps = path / "disparity" / "timestamps.txt"
            stamps = stamps if stamps.exists() else path / "images" / "timestamps.txt"
            t_disp = read_timestamps(_require(stamps, "timestamps"))
        geometry = left_map = right_map = None
        if self.rectify:
            calib = _require(path / "calibration" / "cam_to_cam.yaml", "calibration")
            rect0 = read_rectified_views(calib)["cam0"]  # camRect0 = camRect3 size
            right_xy = read_dsec_rectify_map(
                _require(ev / "right" / "rectify_map.h5", "right rectify map"),
                rect0.height,
                rect0.width,
            )
            if self.left == "images":
                geometry = intensity_event_geometry(calib, right_xy.xy, size=self.size)
                right_map = geometry.event_map
            else:
                left_map = read_dsec_rectify_map(
                    _require(ev / "left" / "rectify_map.h5", "left rectify map"),
                    rect0.height,
                    rect0.width,
                )
                right_map = right_xy
        return _Seq(name, path, images, t_images, disp_files, t_disp, geometry, left_map, right_map)

    def _sample_indices(self, seq: _Seq) -> list[tuple[int, int]]:
        """``(image index, disparity index)`` per sample (-1 where not used)."""
        from evstereo.events.io.dsec import DsecEventsFile

        with DsecEventsFile(_require(seq.path / "events" / "right" / "events.h5", "events")) as f:
            t_first, t_last = f.t_offset, f.t_end_us
        if self.left == "images" and self.with_ground_truth:
            pos = np.clip(np.searchsorted(seq.image_t, seq.disparity_t), 1, len(seq.image_t) - 1)
            pos = np.where(len(seq.image_t) == 1, 0, pos)
            before = np.maximum(pos - 1, 0)
            nearer = np.abs(seq.image_t[before] - seq.disparity_t) <= np.abs(
                seq.image_t[pos] - seq.disparity_t
            )
            image_of = np.where(nearer, before, pos)
            gap = np.abs(seq.image_t[image_of] - seq.disparity_t)
            pairs = [(int(i), k) for k, i in enumerate(image_of) if gap[k] <= MATCH_TOLERANCE_US]
            times = seq.image_t[[i for i, _ in pairs]] if pairs else np.zeros(0, np.int64)
        elif self.left == "images":
            pairs = [(i, -1) for i in range(len(seq.image_t))]
            times = seq.image_t
        else:
            pairs = [(-1, k) for k in range(len(seq.disparity_t))]
            times = seq.disparity_t
        return [
            pair
            for pair, t in zip(pairs, times, strict=True)
            if t - self.window_us >= t_first and t <= t_last + 1
        ]

    def __len__(self) -> int:
        return len(self.samples)

    def _events(self, seq: _Seq, side: str, t0: int, t1: int) -> Events | RectifiedEvents:
        from evstereo.events.io.dsec import DsecEventsFile

        mapping = seq.right_map if side == "right" else seq.left_map
        kwargs = {}
        if mapping is not None:
            kwargs = {"height": mapping.raw_size[0], "width": mapping.raw_size[1]}
        with DsecEventsFile(seq.path / "events" / side / "events.h5", **kwargs) as f:
            events = f.read(t0, t1)
        if mapping is None:
            return events
        return rectify_events(events, mapping, subpixel=True)

    def _voxel(self, events: Events | RectifiedEvents, t0: int, t1: int) -> torch.Tensor:
        """The window's voxel grid; rectified events are splatted at their sub-pixel
        positions, so a magnifying rectification leaves no empty lines."""
        from evstereo.events.representations import to_voxel_grid

        options = {"normalize": self.normalize_voxel, "t_start_us": t0, "t_end_us": t1}
        if isinstance(events, RectifiedEvents):
            voxel = events.to_voxel_grid(self.num_bins, allow_empty=True, **options)
        else:
            voxel = to_voxel_grid(events, self.num_bins, allow_empty=True, **options)
        return torch.from_numpy(np.ascontiguousarray(voxel, np.float32))

    @staticmethod
    def _whole_pixels(events: Events | RectifiedEvents) -> Events:
        return events.to_events() if isinstance(events, RectifiedEvents) else events

    def __getitem__(self, item: int) -> dict[str, Any]:
        from evstereo.viz.images import read_disparity_png

        s, i, k = self.samples[item]
        seq = self.sequences[s]
        t_us = int(seq.image_t[i]) if i >= 0 else int(seq.disparity_t[k])
        t0 = t_us - self.window_us
        sample: dict[str, Any] = {}
        if self.left == "images":
            left = self._left_image(seq, i)
            sample["left"], sample["left_blurred"] = left, left.clone()
        else:
            left_events = self._events(seq, "left", t0, t_us)
            sample["left_events"] = self._whole_pixels(left_events)
            sample["left_voxel"] = self._voxel(left_events, t0, t_us)
        right = self._events(seq, "right", t0, t_us)
        sample["right_events"] = self._whole_pixels(right)
        sample["right_voxel"] = self._voxel(right, t0, t_us)
        if self.with_ground_truth:
            disparity = read_disparity_png(seq.disparity_files[k])
            if self.left == "images":
                disparity = transfer_image_disparity(disparity, seq.geometry)
            sample["disparity_left"] = torch.from_numpy(disparity[None].astype(np.float32))
        sample["t_us"] = t_us
        sample["sequence"] = seq.name
        sample["frame_index"] = i if i >= 0 else k
        return sample

    def _left_image(self, seq: _Seq, i: int) -> torch.Tensor:
        rgb = _read_rgb(seq.image_files[i])
        geometry = seq.geometry
        if geometry is not None:
            rect1 = geometry.rect1
            if rgb.shape[:2] != (rect1.height, rect1.width):
                raise FormatError(
                    f"{seq.image_files[i]} is HxW {rgb.shape[0]}x{rgb.shape[1]}, camRect1 of the "
                    f"calibration is {rect1.height}x{rect1.width}"
                )
            mapping = geometry.image_map
            scale = geometry.rectification.focal_px / rect1.K[0, 0]
            if scale < 0.75:  # shrink first (area filter) so the remap does not alias
                w, h = max(1, round(rect1.width * scale)), max(1, round(rect1.height * scale))
                rgb = cv2.resize(np.ascontiguousarray(rgb), (w, h), interpolation=cv2.INTER_AREA)
                factor = np.array([w / rect1.width, h / rect1.height], np.float32)
                mapping = (mapping + 0.5) * factor - 0.5
            rgb = cv2.remap(
                np.ascontiguousarray(rgb),
                mapping[..., 0],
                mapping[..., 1],
                cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=0,
            )
        array = np.asarray(rgb, np.float32).transpose(2, 0, 1) / 255.0
        return torch.from_numpy(np.ascontiguousarray(array))
