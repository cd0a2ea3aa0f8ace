"""Measure the rig module (rectification, clock offset, contrast threshold) and write
docs/results/rig.json, docs/results/rig.md and the pictures of docs/real-rig.md.

    uv run python scripts/results_rig.py [--shared DATA_DIR] [--quick]

DATA_DIR holds ``calibration/dsec_cam_to_cam.yaml`` (the DSEC calibration) and
``real-events/evt2_sample.raw`` (a Prophesee 640x480 EVT2 recording); without them the DSEC rows
and pictures are left out.

Every number in the written files comes from this script.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from evstereo.events import Events
from evstereo.fileio import write_bytes_atomic, write_text_atomic
from evstereo.rig import (
    CameraModel,
    Frames,
    Rig,
    estimate_contrast_threshold,
    offset_from_activity,
    offset_from_triggers,
    read_rig,
    rectify_events,
    rectify_image,
    rectify_pair,
)
from evstereo.rig.calibration import make_transform
from evstereo.rig.checks import check_rectification
from evstereo.rig.overlay import encode_png, epipolar_check_image
from evstereo.rig.rectify import undistort_points
from evstereo.rig.sync import _interval_correlation, frame_difference_energy
from evstereo.rig.toy import ToyScene, simulate_events

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- results_rig:empty-pixels:begin -->", "<!-- results_rig:empty-pixels:end -->"


def rectification_errors(rig: Rig, rect, n: int, seed: int, depth: tuple[float, float]) -> dict:
    check = check_rectification(rig, rect, n=n, seed=seed, depth_m=depth)
    return {
        "points": check.points,
        "row_max_px": check.row_max_px,
        "row_mean_px": check.row_mean_px,
        "disparity_max_px": check.disparity_max_px,
        "focal_px": rect.focal_px,
        "size": [rect.height, rect.width],
    }


def synthetic_rigs() -> dict[str, Rig]:
    left = CameraModel(
        "frame",
        320,
        240,
        [[300.0, 0, 158], [0, 302.0, 121], [0, 0, 1]],
        "radtan",
        [-0.28, 0.09, 0.001, -0.0015, -0.01],
    )
    radtan = CameraModel(
        "event",
        160,
        120,
        [[120.0, 0, 81], [0, 120.5, 59], [0, 0, 1]],
        "radtan",
        [-0.15, 0.03, -0.001, 0.002],
    )
    fisheye = CameraModel(
        "event",
        160,
        120,
        [[110.0, 0, 81], [0, 110.5, 59], [0, 0, 1]],
        "equidistant",
        [0.05, -0.01, 0.002, 0.0],
    )
    T = make_transform(cv2.Rodrigues(np.array([0.02, -0.04, 0.015]))[0], [-0.12, 0.004, -0.006])
    return {
        name: Rig(
            {"frame": left, "event": right},
            {("event", "frame"): T},
            default_pair=("frame", "event"),
        )
        for name, right in (
            ("synthetic radtan+radtan", radtan),
            ("synthetic radtan+equidistant", fisheye),
        )
    }


def measure_rectification(shared: Path | None, n: int) -> list[dict]:
    rows = []
    for name, rig in synthetic_rigs().items():
        for alpha in (0.0, 1.0):
            rect = rectify_pair(rig, size=(144, 192), alpha=alpha)
            rows.append(
                {"rig": name, "alpha": alpha, **rectification_errors(rig, rect, n, 0, (1.0, 20.0))}
            )
    calib = None if shared is None else shared / "calibration" / "dsec_cam_to_cam.yaml"
    if calib is not None and calib.is_file():
        rig = read_rig(calib)
        for alpha in (0.0, 1.0):
            rect = rectify_pair(rig, size=(480, 640), alpha=alpha)
            rows.append(
                {
                    "rig": "DSEC cam1 (RGB) + cam3 (event)",
                    "alpha": alpha,
                    **rectification_errors(rig, rect, n, 0, (3.0, 50.0)),
                }
            )
        for alpha in (0.0, 1.0):  # the event camera on the left: mirrored views
            rect = rectify_pair(rig, "cam2", "cam0", size=(480, 640), alpha=alpha, swap=True)
            rows.append(
                {
                    "rig": "DSEC cam2 (RGB) + cam0 (event, on the left), swap=True",
                    "alpha": alpha,
                    **rectification_errors(rig, rect, n, 0, (3.0, 50.0)),
                }
            )
    return rows


# --- empty pixels after rectification ------------------------------------------------------


def panned_texture_events(height: int, width: int, seed: int, window_us: int = 50_000) -> Events:
    """Events of a procedural texture (contrast equalised) panning across an ``height`` x
    ``width`` sensor by (1, 0.5) px per 2.5 ms frame, from the project's simulator
    (``v2e_default`` preset): a dense, real-looking stream."""
    from evstereo.sim import EventSimulator
    from evstereo.sim.textures import luminance, procedural_texture

    rng = np.random.default_rng(seed)
    texture = luminance(procedural_texture(rng, 1024, "noise"))
    rank = np.argsort(np.argsort(texture.ravel())).reshape(texture.shape) / texture.size
    texture = (0.05 + 0.9 * rank).astype(np.float32)
    times = np.arange(0, window_us + 1, 2_500)
    frames = np.stack(
        [
            cv2.warpAffine(
                texture,
                np.float32([[1, 0, -1.0 * k], [0, 1, -0.5 * k]]),
                (width, height),
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_REFLECT,
            )  # fmt: skip
            for k in range(len(times))
        ]
    ).astype(np.float32)
    return EventSimulator.from_preset("v2e_default", height, width, seed=seed).simulate(
        frames, times
    )


@dataclass(frozen=True)
class EmptyPixelSetup:
    """The DSEC rectification (cam1 + cam3, 480x640, alpha 0) and its maps.

    Attributes:
        seen: ``(480, 640)`` raw pixels whose rounded rectified position is inside the view.
        source: ``(480, 640, 2)`` the raw pixel nearest each rectified pixel's source.
        unreached: fraction of rectified pixels that no raw pixel rounds to.
    """

    rect: object
    seen: np.ndarray
    source: np.ndarray
    unreached: float


def empty_pixel_setup(rig: Rig) -> EmptyPixelSetup:
    from evstereo.rig import event_forward_map, image_backward_map

    rect = rectify_pair(rig, size=(480, 640))
    rounded = np.rint(event_forward_map(rect, "right").xy)
    seen = (
        (rounded[..., 0] >= 0)
        & (rounded[..., 0] < rect.width)
        & (rounded[..., 1] >= 0)
        & (rounded[..., 1] < rect.height)
    )
    reached = np.zeros(rect.size, bool)
    xy = rounded[seen].astype(np.intp)
    reached[xy[:, 1], xy[:, 0]] = True
    raw_h, raw_w = rect.right.size
    source = np.rint(image_backward_map(rect, "right")).astype(np.intp)
    source[..., 0] = np.clip(source[..., 0], 0, raw_w - 1)
    source[..., 1] = np.clip(source[..., 1], 0, raw_h - 1)
    return EmptyPixelSetup(rect, seen, source, float(1.0 - reached.mean()))


def empty_fractions(events: Events, setup: EmptyPixelSetup) -> dict:
    """Pixels without any event: raw (over the raw pixels the rectified view sees), rectified
    with positions rounded and with positions splatted bilinearly; and holes: rectified pixels
    left empty although the raw pixel they come from has events."""
    from evstereo.events import to_count_image

    raw = to_count_image(events).sum(0)
    sub = rectify_events(events, setup.rect, subpixel=True)
    rounded = to_count_image(rectify_events(events, setup.rect).to_events()).sum(0)
    splat = sub.to_count_image().sum(0)
    source_has = raw[setup.source[..., 1], setup.source[..., 0]] > 0
    return {
        "events": len(events),
        "events_kept": len(sub),
        "raw_empty": float((raw[setup.seen] == 0).mean()),
        "rounded_empty": float((rounded == 0).mean()),
        "splat_empty": float((splat == 0).mean()),
        "rounded_holes": float((source_has & (rounded == 0)).mean()),
        "splat_holes": float((source_has & (splat == 0)).mean()),
    }


def measure_empty_pixels(shared: Path | None, quick: bool) -> dict | None:
    calib = None if shared is None else shared / "calibration" / "dsec_cam_to_cam.yaml"
    if calib is None or not calib.is_file():
        return None
    from evstereo.events.io import read as read_events

    rig = read_rig(calib)
    setup = empty_pixel_setup(rig)
    rows = []
    simulated = panned_texture_events(480, 640, seed=5, window_us=20_000 if quick else 50_000)
    for window_ms in (5, 20) if quick else (5, 20, 50):
        window = simulated.window(0, window_ms * 1000)
        rows.append(
            {
                "events_source": "simulated textured pan (v2e_default)",
                "window_ms": window_ms,
                **empty_fractions(window, setup),
            }
        )
    real = shared / "real-events" / "evt2_sample.raw"
    if real.is_file():
        stream = read_events(real)
        if stream.sensor_size == (480, 640):
            t0 = int(stream.t[0])
            for window_ms in (10, 50):
                rows.append(
                    {
                        "events_source": "real Prophesee Gen3 EVT2 recording",
                        "window_ms": window_ms,
                        **empty_fractions(stream.window(t0, t0 + window_ms * 1000), setup),
                    }
                )
    return {
        "rig": "DSEC cam1 (RGB) + cam3 (event), rectified to 480x640, alpha 0",
        "raw_focal_px": float(rig.camera("cam3").K[0, 0]),
        "rectified_focal_px": setup.rect.focal_px,
        "raw_pixels_seen": float(setup.seen.mean()),
        "rectified_unreached": setup.unreached,
        "rows": rows,
    }


def empty_pixel_picture(shared: Path | None, out_dir: Path) -> list[str]:
    """Count images of one simulated window: raw, rectified rounded, rectified splatted
    (pixels without events black), a 200x200 crop of each and the whole views beside."""
    calib = None if shared is None else shared / "calibration" / "dsec_cam_to_cam.yaml"
    if calib is None or not calib.is_file():
        return []
    from evstereo.events import to_count_image

    rect = empty_pixel_setup(read_rig(calib)).rect
    events = panned_texture_events(480, 640, seed=5, window_us=50_000)
    sub = rectify_events(events, rect, subpixel=True)
    images = [
        to_count_image(events).sum(0),
        to_count_image(rectify_events(events, rect).to_events()).sum(0),
        sub.to_count_image().sum(0),
    ]

    def shade(counts: np.ndarray) -> np.ndarray:
        scale = np.percentile(counts[counts > 0], 99)
        gray = 0.25 + 0.75 * np.clip(counts / scale, 0, 1)
        rgb = np.repeat(np.where(counts > 0, gray, 0.0)[..., None], 3, 2)
        return (rgb * 255 + 0.5).astype(np.uint8)

    crop = (slice(20, 220), slice(20, 220))  # the top-left corner, where the map bends most
    crops = [
        cv2.resize(shade(c)[crop], (400, 400), interpolation=cv2.INTER_NEAREST) for c in images
    ]
    gap = np.full((400, 8, 3), 255, np.uint8)
    row = np.concatenate([crops[0], gap, crops[1], gap, crops[2]], 1)
    write_bytes_atomic(out_dir / "rectified_empty_pixels.png", encode_png(row))
    (out_dir / "rectified_empty_pixels.png").chmod(0o644)
    return ["rectified_empty_pixels.png"]


def toy_recording(seed: int, c_on: float, c_off: float, duration_us: int, shape=(16, 20)):
    scene = ToyScene(*shape, seed=seed)
    events = simulate_events(
        scene, np.arange(0, duration_us, 250), threshold_on=c_on, threshold_off=c_off
    )
    t = np.arange(5_000, duration_us - 5_000, 10_000)
    images = np.stack([scene.intensity(x) for x in t])
    return scene, events, t, images


def measure_offsets(seeds: list[int]) -> dict:
    rng = np.random.default_rng(7)
    activity = []
    for seed in seeds:
        _, events, t, images = toy_recording(seed, 0.2, 0.2, 800_000)
        for offset in (-37_500, 4_321, 250_000):
            est = offset_from_activity(events, Frames.from_timestamps(t + offset, 0, images))
            activity.append(
                {
                    "seed": seed,
                    "offset_us": offset,
                    "estimate_us": est.offset_us,
                    "error_us": est.offset_us - offset,
                    "confidence": est.confidence,
                    "ambiguity": est.ambiguity,
                }
            )
    triggers = []
    for seed in seeds:
        r = np.random.default_rng(seed)
        t_true = np.cumsum(r.uniform(9_800, 10_200, 300)).astype(np.int64)
        offset = int(r.integers(-5_000_000, 5_000_000))
        frames = t_true + offset + r.integers(-30, 31, t_true.size)
        lost = r.choice(t_true.size, 5, replace=False)
        est = offset_from_triggers(np.delete(t_true, lost), frames)
        triggers.append(
            {
                "seed": seed,
                "offset_us": offset,
                "error_us": est.offset_us - offset,
                "lost_pulses": 5,
                "jitter_us": 30,
                "ambiguity": est.ambiguity,
            }
        )
    del rng
    errors = np.abs([a["error_us"] for a in activity])
    return {
        "activity": {
            "frame_period_us": 10_000,
            "rows": activity,
            "abs_error_mean_us": float(errors.mean()),
            "abs_error_max_us": float(errors.max()),
            "mean_signed_error_us": float(np.mean([a["error_us"] for a in activity])),
        },
        "triggers": {
            "rows": triggers,
            "abs_error_max_us": float(np.abs([t["error_us"] for t in triggers]).max()),
        },
    }


def measure_thresholds(seeds: list[int]) -> dict:
    rows = []
    for seed in seeds:
        for c_on, c_off in ((0.15, 0.15), (0.2, 0.2), (0.3, 0.3), (0.25, 0.15)):
            _, events, t, images = toy_recording(seed, c_on, c_off, 500_000)
            fit = estimate_contrast_threshold(
                Frames.from_timestamps(t, 0, images), events, separate=True
            )
            row = {
                "seed": seed,
                "c_on": c_on,
                "c_off": c_off,
                "fit_on": fit.threshold_on,
                "fit_off": fit.threshold_off,
                "rel_error_on": fit.threshold_on / c_on - 1,
                "rel_error_off": fit.threshold_off / c_off - 1,
            }
            if c_on == c_off:
                row.update(fit_single=fit.threshold, rel_error_single=fit.threshold / c_on - 1)
            rows.append(row)
    single = np.abs([r["rel_error_single"] for r in rows if "rel_error_single" in r])
    separate = np.abs([e for r in rows for e in (r["rel_error_on"], r["rel_error_off"])])
    return {
        "rows": rows,
        "single_abs_rel_error_mean": float(single.mean()),
        "single_abs_rel_error_max": float(single.max()),
        "separate_abs_rel_error_mean": float(separate.mean()),
        "separate_abs_rel_error_max": float(separate.max()),
    }


# --- pictures ------------------------------------------------------------------------------


def render_plane(
    camera: CameraModel, T_cam_ref: np.ndarray, depth_m: float, shift_m: float = 0.0
) -> np.ndarray:
    """Raw image of ``camera`` looking at a textured plane ``Z = depth_m`` of the reference
    (left) frame: a checkerboard with circles, shifted by ``shift_m`` along x."""
    ys, xs = np.mgrid[0 : camera.height, 0 : camera.width]
    rays = undistort_points(camera, np.stack([xs.ravel(), ys.ravel()], 1).astype(float))
    d = np.concatenate([rays, np.ones((len(rays), 1))], 1) @ T_cam_ref[:3, :3]  # in the ref frame
    c = -T_cam_ref[:3, :3].T @ T_cam_ref[:3, 3]
    s = (depth_m - c[2]) / d[:, 2]
    P = c + s[:, None] * d
    x, y = P[:, 0] - shift_m, P[:, 1]
    img = 0.35 + 0.05 * np.sin(x)  # a dim background with a slow ramp
    for cx, cy, r, level in (
        (-2.0, -1.0, 0.6, 0.9),
        (0.5, 0.3, 0.8, 0.1),
        (2.4, -1.2, 0.5, 0.75),
        (-1.2, 1.4, 0.4, 0.95),
    ):
        img = np.where(np.hypot(x - cx, y - cy) < r, level, img)
    bars = (np.abs(y - 2.2) < 0.15) & (np.floor(x / 0.5) % 2 == 0)
    img = np.where(bars, 0.85, img)
    return np.clip(img, 0, 1).reshape(camera.height, camera.width).astype(np.float32)


def small_png(image: np.ndarray, width: int) -> bytes:
    h, w = image.shape[:2]
    out = cv2.resize(image, (width, int(round(h * width / w))), interpolation=cv2.INTER_AREA)
    return encode_png(out)


def make_pictures(shared: Path | None, out_dir: Path) -> list[str]:
    written = []
    calib = None if shared is None else shared / "calibration" / "dsec_cam_to_cam.yaml"
    if calib is not None and calib.is_file():
        rig = read_rig(calib)
        pair = rig.pair()
        T_rl = make_transform(pair.R, pair.T)
        left = render_plane(pair.left, np.eye(4), 8.0)
        before = render_plane(pair.right, T_rl, 8.0, 0.0)
        after = render_plane(pair.right, T_rl, 8.0, 0.02)
        change = np.log(after + 1e-3) - np.log(before + 1e-3)
        ys, xs = np.nonzero(np.abs(change) > 0.2)
        p = np.sign(change[ys, xs]).astype(np.int8)
        events = Events(x=xs, y=ys, t=np.zeros(len(xs), np.int64), p=p, height=480, width=640)
        raw_ev = np.full((480, 640, 3), 0.5, np.float32)
        raw_ev[ys[p > 0], xs[p > 0]] = (1, 0.15, 0.15)
        raw_ev[ys[p < 0], xs[p < 0]] = (0.15, 0.35, 1)
        left_small = cv2.resize(
            np.repeat(left[..., None], 3, 2), (640, 480), interpolation=cv2.INTER_AREA
        )
        raw = np.concatenate([left_small, raw_ev], 1)
        write_bytes_atomic(out_dir / "raw_pair.png", small_png((raw * 255).astype(np.uint8), 640))
        rect = rectify_pair(rig, size=(480, 640))
        left_rect = rectify_image(left, rect, "left")
        moved = rectify_events(events, rect)
        check = epipolar_check_image(
            left_rect,
            moved,
            line_every_px=40,
            right_background=np.full(left_rect.shape, 0.6, np.float32),
        )
        write_bytes_atomic(out_dir / "rectified_check.png", small_png(check, 640))
        written += ["raw_pair.png", "rectified_check.png"]
    # Sync: correlation against offset on the toy recording.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _, events, t, images = toy_recording(3, 0.2, 0.2, 800_000)
    offset = 4_321
    frames = Frames.from_timestamps(t + offset, 0, images)
    est = offset_from_activity(events, frames)
    energy = frame_difference_energy(frames)
    edges = frames.t_us.astype(float)
    lags = np.arange(-60_000, 60_001, 500.0)
    corr = _interval_correlation(events.t.astype(float), edges, energy / np.diff(edges), lags)
    fig, axes = plt.subplots(1, 2, figsize=(8, 2.6), dpi=90)
    rate = np.histogram(events.t, bins=np.arange(0, 400_001, 10_000))[0]
    axes[0].plot(np.arange(0, 400_000, 10_000) / 1e3, rate / rate.max(), label="event rate")
    axes[0].plot(
        (t[:40] + offset) / 1e3, energy[:40] / energy[:40].max(), label="frame-difference energy"
    )
    axes[0].set_xlabel("time on each camera's clock (ms)")
    axes[0].legend(fontsize=7)
    axes[1].plot(lags / 1e3, corr)
    axes[1].axvline(offset / 1e3, color="k", ls="--", lw=0.8, label=f"true {offset} us")
    axes[1].axvline(
        est.offset_us / 1e3, color="r", lw=0.8, label=f"estimate {est.offset_us:.0f} us"
    )
    axes[1].set_xlabel("candidate offset (ms)")
    axes[1].set_ylabel("correlation")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    tmp = out_dir / ".sync_correlation.tmp.png"
    fig.savefig(tmp)
    plt.close(fig)
    write_bytes_atomic(out_dir / "sync_correlation.png", tmp.read_bytes())
    tmp.unlink()
    written.append("sync_correlation.png")
    for name in written:
        (out_dir / name).chmod(0o644)
    return written


def empty_pixel_markdown(empty: dict | None) -> list[str]:
    if empty is None:
        return ["", "Empty pixels after rectification: not measured (no DSEC calibration given)."]
    lines = [
        "",
        f"Empty pixels after rectification, {empty['rig']}: the rectified focal length "
        f"{empty['rectified_focal_px']:.1f} px against the raw event camera's "
        f"{empty['raw_focal_px']:.1f} px magnifies the event sensor, and "
        f"{100 * empty['rectified_unreached']:.1f} % of the rectified pixels are reached by no "
        "raw pixel when positions are rounded. Columns: the share of pixels without any event "
        f"in the raw count image (over the {100 * empty['raw_pixels_seen']:.1f} % of raw pixels "
        "the rectified view sees), in the rectified count image with positions rounded "
        "(`rectify_events(...).to_events()`) and splatted bilinearly "
        "(`rectify_events(..., subpixel=True).to_count_image()`); holes: rectified pixels left "
        "empty although the raw pixel they come from (nearest source pixel) has events.",
        "",
        "| source | window (ms) | events | raw empty | rounded empty | splatted empty "
        "| rounded holes | splatted holes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in empty["rows"]:
        lines.append(
            f"| {r['events_source']} | {r['window_ms']} | {r['events']} | "
            f"{100 * r['raw_empty']:.1f} % | {100 * r['rounded_empty']:.1f} % | "
            f"{100 * r['splat_empty']:.1f} % | {100 * r['rounded_holes']:.2f} % | "
            f"{100 * r['splat_holes']:.3f} % |"
        )
    return lines


def markdown(result: dict) -> str:
    lines = [
        "## Rig: rectification, clock offset, contrast threshold",
        "",
        f"Written by `{result['command']}` ({result['date']}). Rectification error over random 3-D points "
        "seen by both cameras, projected with distortion (`cv2.projectPoints`) and rectified with "
        "`rectify_points`; disparity error against f·B/Z.",
        "",
        "| rig | alpha | size (HxW) | f (px) | points | row max (px) | row mean (px) | disparity max (px) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rectification"]:
        lines.append(
            f"| {r['rig']} | {r['alpha']:.0f} | {r['size'][0]}x{r['size'][1]} | {r['focal_px']:.1f} | {r['points']} | "
            f"{r['row_max_px']:.2e} | {r['row_mean_px']:.2e} | {r['disparity_max_px']:.2e} |"
        )
    lines += empty_pixel_markdown(result.get("empty_pixels"))
    a, tr = result["offset"]["activity"], result["offset"]["triggers"]
    lines += [
        "",
        "Clock offset on the toy scene (`evstereo.rig.toy`, 16x20 pixels, frames at 100 Hz, "
        f"{len(a['rows'])} runs over seeds and offsets):",
        "",
        "| method | mean abs error (us) | max abs error (us) | note |",
        "|---|---|---|---|",
        f"| activity correlation | {a['abs_error_mean_us']:.0f} | {a['abs_error_max_us']:.0f} | mean signed error "
        f"{a['mean_signed_error_us']:.0f} us: events lag the change (a pixel fires once its change reaches C) |",
        f"| triggers (5 lost pulses, 30 us jitter) | - | {tr['abs_error_max_us']:.0f} | |",
        "",
        "Contrast threshold on the toy scene (frames at 100 Hz over 0.5 s, ideal pixels):",
        "",
        "| fit | mean abs relative error | max abs relative error |",
        "|---|---|---|",
        f"| single C (ON = OFF) | {result['threshold']['single_abs_rel_error_mean']:.3f} | {result['threshold']['single_abs_rel_error_max']:.3f} |",
        f"| separate C_on, C_off | {result['threshold']['separate_abs_rel_error_mean']:.3f} | {result['threshold']['separate_abs_rel_error_max']:.3f} |",
        "",
        "| seed | C_on | C_off | fitted C_on | fitted C_off |",
        "|---|---|---|---|---|",
    ]
    for r in result["threshold"]["rows"]:
        lines.append(
            f"| {r['seed']} | {r['c_on']} | {r['c_off']} | {r['fit_on']:.3f} | {r['fit_off']:.3f} |"
        )
    lines += [
        "",
        f"Measured on {result['machine']} under load from other jobs; run time {result['seconds']:.0f} s.",
        "",
    ]
    return "\n".join(lines)


def update_walkthrough(doc: Path, result: dict) -> None:
    """Write the empty-pixel table between the markers of docs/real-rig.md."""
    text = doc.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{doc} lacks the markers {BEGIN} ... {END}")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    table = "\n".join(empty_pixel_markdown(result.get("empty_pixels"))).strip()
    block = f"{BEGIN}\nWritten by `{result['command']}` ({result['date']}).\n\n{table}\n{END}"
    write_text_atomic(doc, head + block + tail)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--quick", action="store_true", help="fewer seeds and points")
    args = parser.parse_args(argv)
    shared = args.shared if args.shared.is_dir() else None
    start = time.time()
    seeds = [0, 1] if args.quick else [0, 1, 2, 3]
    result = {
        "command": "uv run python scripts/results_rig.py" + (" --quick" if args.quick else ""),
        "date": time.strftime("%Y-%m-%d"),
        "machine": f"{platform.machine()} {platform.processor() or ''} Python {sys.version.split()[0]}".strip(),
        "rectification": measure_rectification(shared, 2000 if args.quick else 20000),
        "offset": measure_offsets(seeds),
        "threshold": measure_thresholds(seeds),
        "empty_pixels": measure_empty_pixels(shared, args.quick),
        "images": make_pictures(shared, ROOT / "docs" / "images" / "rig")
        + empty_pixel_picture(shared, ROOT / "docs" / "images" / "rig"),
    }
    result["seconds"] = time.time() - start
    write_text_atomic(ROOT / "docs" / "results" / "rig.json", json.dumps(result, indent=2) + "\n")
    write_text_atomic(ROOT / "docs" / "results" / "rig.md", markdown(result))
    update_walkthrough(ROOT / "docs" / "real-rig.md", result)
    print(markdown(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
