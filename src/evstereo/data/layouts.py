"""Writers of tiny files in the exact published layouts of DSEC, MVSEC and Stereo Blur.

They exist for tests and documentation examples: each writes a small, self-consistent
recording (a planar scene at a known depth, random events, random textures) that the loaders
of :mod:`evstereo.data` read as they read the real data sets.

- :func:`write_dsec_sequence`: ``<root>/<seq>/{events,images,disparity,calibration}`` with a
  DSEC-like rig (four cameras, rectifying rotations from ``cv2.stereoRectify``) at any scale.
- :func:`write_mvsec_sequence`: ``<root>/<seq>_data.hdf5`` and ``<root>/<seq>_gt.hdf5``.
- :func:`write_stereoblur_sequence`: ``<root>/<seq>/{image_left, ..., disparity_left, ...}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import h5py
import numpy as np
import yaml

from evstereo.events import Events
from evstereo.fileio import atomic_path, write_bytes_atomic, write_text_atomic

DSEC_T_OFFSET_US = 48_000_000_000


# --- DSEC ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DsecScene:
    """What :func:`write_dsec_sequence` wrote: the plane's depth in camRect1 (metres), the
    image and disparity times (µs, absolute) and the calibration file."""

    depth_m: float
    image_t_us: np.ndarray
    disparity_t_us: np.ndarray
    calibration: Path


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an 8- or 16-bit ``(H, W)`` or BGR ``(H, W, 3)`` image as PNG (atomically)."""
    ok, encoded = cv2.imencode(".png", np.ascontiguousarray(image))
    if not ok:  # pragma: no cover - OpenCV failure
        raise OSError(f"could not encode {path}")
    return write_bytes_atomic(path, encoded.tobytes())


def _rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    return cv2.Rodrigues(np.array([rx, ry, rz], np.float64))[0]


def _dsec_rig(scale: float) -> dict:
    """Raw cameras ``{name: (K, D, (w, h))}`` and extrinsics ``T_10, T_21, T_32`` of a rig
    shaped like DSEC's (event cameras 640x480, RGB 1440x1080, baselines 4.4 / 51 / 4.6 cm)."""

    def K(f, cx, cy):
        return np.array([[f * scale, 0, cx * scale], [0, f * scale, cy * scale], [0, 0, 1.0]])

    cams = {
        "cam0": (K(556.7, 342.4, 215.1), [-0.098, 0.21, -3.6e-4, 6.7e-5], (640, 480)),
        "cam1": (K(1188.2, 720.6, 567.3), [-0.2, 0.08, 1.0e-3, -1.0e-3], (1440, 1080)),
        "cam2": (K(1235.6, 698.5, 549.3), [-0.2, 0.08, 6.7e-4, -5.9e-4], (1440, 1080)),
        "cam3": (K(555.6, 321.0, 224.7), [-0.109, 0.268, 4.2e-4, -8.1e-3], (640, 480)),
    }
    cams = {
        n: (k, np.array(d), (round(w * scale), round(h * scale)))
        for n, (k, d, (w, h)) in cams.items()
    }
    T = {}
    for key, rot, t in (
        ("T_10", (-0.0047, 0.0219, -0.0099), (-0.0441, 0.0009, -0.0122)),
        ("T_21", (-0.0068, -0.0001, 0.0175), (-0.5091, -0.0021, 0.0062)),
        ("T_32", (0.0144, 0.0192, 0.0031), (-0.0457, -0.0009, 0.0144)),
    ):
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = _rotation(*rot), t
        T[key] = M
    return {"cameras": cams, "extrinsics": T}


def _stereo_rectify(cams: dict, a: str, b: str, T_ba: np.ndarray):
    Ka, Da, size = cams[a]
    Kb, Db, _ = cams[b]
    R1, R2, P1, _, Q, *_ = cv2.stereoRectify(
        Ka, Da, Kb, Db, size, T_ba[:3, :3], T_ba[:3, 3:], flags=cv2.CALIB_ZERO_DISPARITY, alpha=0
    )
    return R1, R2, P1[:3, :3], Q


def _list(a: np.ndarray) -> list:
    return np.asarray(a, np.float64).tolist()


def write_dsec_calibration(path: str | Path, scale: float = 1.0) -> dict:
    """Write a DSEC-layout ``cam_to_cam.yaml`` of a DSEC-like rig scaled by ``scale``; returns
    the YAML mapping."""
    rig = _dsec_rig(scale)
    cams, T = rig["cameras"], rig["extrinsics"]
    T_30 = T["T_32"] @ T["T_21"] @ T["T_10"]
    R0, R3, K03, Q03 = _stereo_rectify(cams, "cam0", "cam3", T_30)
    R1, R2, K12, Q12 = _stereo_rectify(cams, "cam1", "cam2", T["T_21"])
    rect = {"0": (R0, K03), "1": (R1, K12), "2": (R2, K12), "3": (R3, K03)}
    intrinsics = {}
    for name, (K, D, (w, h)) in cams.items():
        n = name[-1]
        kind = "event" if n in "03" else "frame"
        side = "left" if n in "01" else "right"
        intrinsics[name] = {
            "camera_type": kind,
            "camera_location": side,
            "is_rectified": False,
            "camera_model": "pinhole",
            "camera_matrix": [float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])],
            "distortion_model": "radtan",
            "distortion_coeffs": _list(D),
            "resolution": [w, h],
        }
        Kr = rect[n][1]
        intrinsics[f"camRect{n}"] = {
            "camera_type": kind,
            "camera_location": side,
            "is_rectified": True,
            "camera_model": "pinhole",
            "camera_matrix": [float(Kr[0, 0]), float(Kr[1, 1]), float(Kr[0, 2]), float(Kr[1, 2])],
            "resolution": [w, h],
        }
    extrinsics = {key: _list(M) for key, M in T.items()}
    extrinsics.update({f"R_rect{n}": _list(R) for n, (R, _) in rect.items()})
    data = {
        "intrinsics": intrinsics,
        "extrinsics": extrinsics,
        "disparity_to_depth": {"cams_03": _list(Q03), "cams_12": _list(Q12)},
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, yaml.safe_dump(data, sort_keys=False))
    return data


def _rectify_map(data: dict, n: str) -> np.ndarray:
    """DSEC ``rectify_map``: raw pixel of ``camN`` -> ``camRectN`` position, ``(h, w, 2)``."""
    cam = data["intrinsics"][f"cam{n}"]
    fx, fy, cx, cy = cam["camera_matrix"]
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    fx, fy, cx, cy = data["intrinsics"][f"camRect{n}"]["camera_matrix"]
    P = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    R = np.array(data["extrinsics"][f"R_rect{n}"])
    w, h = cam["resolution"]
    ys, xs = np.mgrid[0:h, 0:w]
    pts = np.stack([xs.ravel(), ys.ravel()], 1).astype(np.float64).reshape(-1, 1, 2)
    out = cv2.undistortPoints(pts, K, np.array(cam["distortion_coeffs"]), R=R, P=P)
    return out.reshape(h, w, 2).astype(np.float32)


def _random_events(rng, n, height, width, t0, t1) -> Events:
    return Events(
        x=rng.integers(0, width, n),
        y=rng.integers(0, height, n),
        t=np.sort(rng.integers(t0, t1, n)),
        p=rng.choice(np.array([-1, 1], np.int8), n),
        height=height,
        width=width,
    )


def _plane_disparity(data: dict, n: str, depth_m: float, pair: str) -> np.ndarray:
    """Disparity on ``camRectN`` of the plane ``z = depth_m`` of the camRect1 frame."""
    intr, ext = data["intrinsics"], data["extrinsics"]
    fx, _, cx, cy = intr[f"camRect{n}"]["camera_matrix"]
    w, h = intr[f"camRect{n}"]["resolution"]
    Q = np.array(data["disparity_to_depth"][pair])
    baseline = 1.0 / Q[3, 2]
    T = {k: np.array(v) for k, v in ext.items() if k.startswith("T_")}
    R1 = np.array(ext["R_rect1"])
    if n == "1":
        R_1n, c = np.eye(3), np.zeros(3)  # camRect1 itself
    else:  # camRect0: rays of cam0 into the camRect1 frame; cam0's centre there
        T_10 = T["T_10"]
        R_1n = R1 @ T_10[:3, :3] @ np.array(ext["R_rect0"]).T
        c = R1 @ T_10[:3, 3]
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    rays = np.stack([(xs - cx) / fx, (ys - cy) / fx, np.ones_like(xs)], -1) @ R_1n.T
    z = (depth_m - c[2]) / rays[..., 2]  # depth along camRectN's axis (its rays have z = 1)
    return (fx * baseline / z).astype(np.float32)


def write_dsec_sequence(
    root: str | Path,
    name: str = "zurich_city_00_a",
    *,
    scale: float = 0.1,
    images: int = 4,
    events_per_ms: int = 20,
    depth_m: float = 12.0,
    seed: int = 0,
) -> DsecScene:
    """Write one DSEC sequence folder in the published layout (scaled by ``scale``).

    Images are at 20 Hz starting 60 ms after ``t_offset``; disparity maps at every other image
    (10 Hz), for the plane at ``depth_m`` in the camRect1 frame: ``disparity/image`` on
    camRect1 (pair cam1-cam2) and ``disparity/event`` on camRect0 (pair cam0-cam3). Events are
    uniform random on both raw 640x480 (scaled) sensors.
    """
    from evstereo.events.io.dsec import write_dsec
    from evstereo.viz.images import write_disparity_png

    rng = np.random.default_rng(seed)
    seq = Path(root) / name
    calib = seq / "calibration" / "cam_to_cam.yaml"
    data = write_dsec_calibration(calib, scale)
    t_img = DSEC_T_OFFSET_US + 60_000 + 50_000 * np.arange(images, dtype=np.int64)
    t_end = int(t_img[-1]) + 10_000
    for side, n in (("left", "0"), ("right", "3")):
        w, h = data["intrinsics"][f"cam{n}"]["resolution"]
        folder = seq / "events" / side
        folder.mkdir(parents=True, exist_ok=True)
        count = events_per_ms * (t_end - DSEC_T_OFFSET_US) // 1000
        events = _random_events(rng, count, h, w, DSEC_T_OFFSET_US, t_end)
        write_dsec(events, folder / "events.h5", t_offset_us=DSEC_T_OFFSET_US, compression=None)
        with atomic_path(folder / "rectify_map.h5") as tmp, h5py.File(tmp, "w") as f:
            f.create_dataset("rectify_map", data=_rectify_map(data, n))
    for side in ("left", "right"):
        w, h = data["intrinsics"]["cam1"]["resolution"]
        folder = seq / "images" / side / "rectified"
        folder.mkdir(parents=True, exist_ok=True)
        for i in range(images):
            texture = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
            write_png(folder / f"{i:06d}.png", texture)
    write_text_atomic(seq / "images" / "timestamps.txt", "".join(f"{t}\n" for t in t_img))
    t_disp = t_img[::2]
    for kind, n, pair in (("image", "1", "cams_12"), ("event", "0", "cams_03")):
        folder = seq / "disparity" / kind
        folder.mkdir(parents=True, exist_ok=True)
        plane = _plane_disparity(data, n, depth_m, pair)
        for i in range(0, images, 2):
            write_disparity_png(folder / f"{i:06d}.png", plane)
    write_text_atomic(seq / "disparity" / "timestamps.txt", "".join(f"{t}\n" for t in t_disp))
    return DsecScene(depth_m, t_img, t_disp, calib)


# --- MVSEC -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class MvsecScene:
    """What :func:`write_mvsec_sequence` wrote: depth and image times (µs), the depth maps
    ``(M, 260, 346)`` and the files."""

    depth_t_us: np.ndarray
    image_t_us: np.ndarray
    depth_m: np.ndarray
    data: Path
    gt: Path


def write_mvsec_sequence(
    root: str | Path,
    name: str = "indoor_flying1",
    *,
    depth_frames: int = 4,
    events_per_ms: int = 30,
    t0_s: float = 1_504_000_000.0,
    seed: int = 0,
) -> MvsecScene:
    """Write ``{name}_data.hdf5`` and ``{name}_gt.hdf5`` in MVSEC's layout (260 x 346).

    Depth frames are at 20 Hz from ``t0_s + 0.1`` s; APS frames at 30 Hz from ``t0_s``; events
    uniform random over ``[t0_s, last depth time + 10 ms]`` on both cameras. Each depth map is
    a ramp from 0.4 m (left columns: disparity above 37 px, masked by the loader) to 4 m, with
    a NaN band in rows 0-9.
    """
    rng = np.random.default_rng(seed)
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    H, W = 260, 346
    depth_t = t0_s + 0.1 + 0.05 * np.arange(depth_frames)
    t_end = depth_t[-1] + 0.01
    image_t = t0_s + np.arange(int((t_end - t0_s) * 30) + 1) / 30.0
    data_path, gt_path = root / f"{name}_data.hdf5", root / f"{name}_gt.hdf5"
    with atomic_path(data_path) as tmp, h5py.File(tmp, "w") as f:
        for camera in ("left", "right"):
            n = int(events_per_ms * (t_end - t0_s) * 1e3)
            rows = np.stack(
                [
                    rng.integers(0, W, n),
                    rng.integers(0, H, n),
                    np.sort(rng.uniform(t0_s, t_end, n)),
                    rng.choice([-1.0, 1.0], n),
                ],
                1,
            ).astype(np.float64)
            group = f.create_group(f"davis/{camera}")
            group.create_dataset("events", data=rows)
            group.create_dataset(
                "image_raw", data=rng.integers(0, 256, (len(image_t), H, W), dtype=np.uint8)
            )
            group.create_dataset("image_raw_ts", data=image_t)
            group.create_dataset(
                "image_raw_event_inds", data=np.searchsorted(rows[:, 2], image_t).astype(np.int64)
            )
    depth = np.broadcast_to(np.linspace(0.4, 4.0, W, dtype=np.float32), (depth_frames, H, W))
    depth = depth.copy()
    depth[:, :10] = np.nan
    with atomic_path(gt_path) as tmp, h5py.File(tmp, "w") as f:
        group = f.create_group("davis/left")
        group.create_dataset("depth_image_rect", data=depth)
        group.create_dataset("depth_image_rect_ts", data=depth_t)
        group.create_dataset("depth_image_raw", data=depth)
        group.create_dataset("depth_image_raw_ts", data=depth_t)
        group.create_dataset("blended_image_rect", data=np.zeros((depth_frames, H, W), np.uint8))
        group.create_dataset("blended_image_rect_ts", data=depth_t)
        group.create_dataset("pose", data=np.tile(np.eye(4), (depth_frames, 1, 1)))
        group.create_dataset("pose_ts", data=depth_t)
    us = np.rint(depth_t * 1e6).astype(np.int64), np.rint(image_t * 1e6).astype(np.int64)
    return MvsecScene(us[0], us[1], depth, data_path, gt_path)


def write_mvsec_rectify_maps(
    folder: str | Path, scene: str = "indoor_flying", shift_px: tuple[float, float] = (0.0, 0.0)
) -> Path:
    """Write ``{scene}_{left,right}_{x,y}_map.txt`` (260 rows of 346 numbers): the identity
    shifted by ``shift_px`` ``(dx, dy)``, a stand-in for MVSEC's rectification maps."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ys, xs = np.mgrid[0:260, 0:346].astype(np.float64)
    for camera in ("left", "right"):
        for axis, plane in (("x", xs + shift_px[0]), ("y", ys + shift_px[1])):
            lines = "\n".join(" ".join(f"{v:.4f}" for v in row) for row in plane)
            write_text_atomic(folder / f"{scene}_{camera}_{axis}_map.txt", lines + "\n")
    return folder


# --- Stereo Blur -------------------------------------------------------------------------------


def write_exr(path: str | Path, values: np.ndarray) -> Path:
    """Write a ``(H, W)`` float32 map as a one-channel (``Y``) OpenEXR file (needs the
    ``OpenEXR`` package)."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_path(path) as tmp:
        OpenEXR.File(header, {"Y": np.ascontiguousarray(values, np.float32)}).write(str(tmp))
    return Path(path)


def write_stereoblur_sequence(
    root: str | Path,
    name: str = "HD720-07-16-53-18",
    *,
    frames: int = 4,
    height: int = 32,
    width: int = 48,
    disparity_px: float = 3.0,
    speed_px: float = 1.0,
    disparity_format: str = "exr",
    masks: bool = True,
    seed: int = 0,
) -> Path:
    """Write one Stereo Blur sequence folder: a smooth random texture moving right by
    ``speed_px`` per frame, seen by the left view ``disparity_px`` further right (constant
    disparity on both views), blurred versions (mean over the frame's motion), ``.exr`` or
    16-bit ``.png`` disparity maps and (optionally) all-255 masks."""
    from evstereo.viz.images import write_disparity_png

    rng = np.random.default_rng(seed)
    seq = Path(root) / name
    for folder in (
        "image_left",
        "image_right",
        "image_left_blur_ga",
        "image_right_blur_ga",
        "disparity_left",
        "disparity_right",
        *(("mask_left", "mask_right") if masks else ()),
    ):
        (seq / folder).mkdir(parents=True, exist_ok=True)
    pad = int(disparity_px + speed_px * (frames + 2)) + 4
    texture = cv2.GaussianBlur(
        rng.uniform(0, 255, (height, width + 2 * pad, 3)).astype(np.float32), (0, 0), 2.0
    )
    texture = (texture - texture.min()) / max(float(np.ptp(texture)), 1e-6) * 255.0

    def view(shift: float) -> np.ndarray:
        M = np.float32([[1, 0, shift - pad], [0, 1, 0]])
        return cv2.warpAffine(texture, M, (width, height), flags=cv2.INTER_LINEAR)

    constant = np.full((height, width), disparity_px, np.float32)
    for k in range(frames):
        stem = f"{k:05d}"
        s = speed_px * k
        right, left = view(s), view(s + disparity_px)
        blur = [np.mean([view(s + o + d) for o in np.linspace(-0.5, 0.5, 5) * speed_px], 0)
                for d in (0.0, disparity_px)]  # fmt: skip
        for folder, image in (
            ("image_right", right),
            ("image_left", left),
            ("image_right_blur_ga", blur[0]),
            ("image_left_blur_ga", blur[1]),
        ):
            write_png(seq / folder / f"{stem}.png", np.round(image).astype(np.uint8))
        for folder in ("disparity_left", "disparity_right"):
            if disparity_format == "exr":
                write_exr(seq / folder / f"{stem}.exr", constant)
            else:
                write_disparity_png(seq / folder / f"{stem}.png", constant)
        if masks:
            for folder in ("mask_left", "mask_right"):
                write_png(seq / folder / f"{stem}.png", np.full((height, width), 255, np.uint8))
    return seq
