"""EDI deblurring and event interpolation with unaligned, predicted and ground-truth-aligned
events, on blur-heavy synthetic data and on real stereo pairs.

* Synthetic deblurring: ``configs/sim/synth-blur-test.yaml`` (300 ms exposure, 8-20 px of motion
  during it); each covered left frame is deblurred (:func:`evstereo.apps.deblur`) with the right
  events as they are (``unaligned``), aligned by the ground truth (``ground_truth``) and by the
  shipped model's disparity (``predicted``, ``predicted_*``), scored against the sharp left
  frame at the exposure's middle.
* Real deblurring (``--data``, a folder of Middlebury scenes): the real left image blurred along
  a 16 px pan, the right events simulated from the real right image along the same pan
  (:mod:`evstereo.eval.real_blur`).
* Interpolation: the middle of three frames rebuilt from the outer two and the events between
  (:func:`evstereo.apps.interpolate`), against linear blending of the two; synthetic
  (``configs/sim/synth-interp-test.yaml``) and real.
* Ablation (``causes``): what each fix of the alignment is worth with ground-truth disparity.
* ``contrast``: the contrast search's settings against fixed values (true alignment).
* ``sensitivity``: the true disparity spoiled in known ways (smooth noise, fattened foreground),
  used over time, an oracle mask on the model's disparity, and EDI's ceiling (events of the
  left view itself): how accurate a disparity must be for EDI to gain.

Every row is scored in RGB PSNR, luminance PSNR (the event camera is monochrome) and SSIM; the
real pairs on the pixels that show the real image throughout the exposure. c modes: ``searched``,
``threshold`` (the simulator's, pure log response) and ``sensor`` (the threshold and the
sensor's lin-log response, :class:`evstereo.apps.edi_response.LinLogResponse`).

``--config configs/sim/synth-blur-val.yaml --name alignment_val --no-interpolation`` writes the
validation page on which choices are made (``docs/results/alignment_val.*``).

Alignment (``docs/applications.md``): for deblurring, ``ground_truth`` and ``predicted`` first
spread the foreground's disparity by ``DEFAULT_FATTEN_PX`` (:func:`evstereo.apps.fatten_foreground`,
chosen on validation data by ``scripts/tune_alignment_fatten.py``; ``predicted_unfattened``
without it), then pull the events to the
left grid from the two right pixels around each partner
(:func:`evstereo.apps.gather_events_to_left_subpixel`) and leave out the left pixels the right
camera does not see (:func:`evstereo.apps.visible_in_right`); ``predicted_push`` moves each
event by the predicted ``D^r`` (:func:`evstereo.apps.align_events`).

Writes ``docs/results/alignment.json`` and ``docs/results/alignment.md``; ``--images`` also
writes the pictures of ``docs/applications.md``.

    uv run python scripts/results_alignment.py --data MIDDLEBURY_DIR --images docs/images/apps
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "sim" / "synth-blur-test.yaml"
INTERP_CONFIG = ROOT / "configs" / "sim" / "synth-interp-test.yaml"
OVERRIDES: dict = {}
THRESHOLD = 0.2  # the simulator's nominal contrast threshold (event preset "clean")
MODES = {  # c mode -> (c, lin-log sensor response?)
    "searched": (None, False),  # nothing known about the sensor: c searched, pure log (EDI)
    "threshold": (THRESHOLD, False),  # the threshold known, pure log response (EDI)
    "sensor": (THRESHOLD, True),  # the calibrated sensor: threshold and lin-log response
}
CONTRAST_SETTINGS = {  # the contrast with the true alignment, pure log response
    "searched in [0.05, 0.8], tv+edge, edge weight 2 (the defaults)": {},
    "searched in [0.05, 0.8], tv+edge, edge weight 1": {"edge_weight": 1.0},
    "searched in [0.05, 0.8], tv alone": {"energy": "tv"},
    "searched in [0.05, 0.8], edge alone": {"energy": "edge"},
    "searched in [0.1, 0.5]": {"c_range": (0.1, 0.5)},
    "searched in [0.15, 0.4]": {"c_range": (0.15, 0.4)},
    "searched in [0.15, 0.4], edge weight 1": {"c_range": (0.15, 0.4), "edge_weight": 1.0},
    "fixed 0.15": {"c": 0.15},
    "fixed 0.2 (the threshold)": {"c": 0.2},
    "fixed 0.25": {"c": 0.25},
}
LR_CHECK_PX = 1.0
MAX_LOG_CORRECTION = 0.6  # EDI's per-pixel correction bound, |log(L(f) / B)| <= 3 thresholds
REAL_SCALES = {"middlebury2003-cones": 160 / 450, "middlebury2003-teddy": 160 / 450,
               "middlebury-tsukuba": 192 / 384}  # fmt: skip
WINDOW_MS = 50.0


def sgbm_right_disparity(left_gray: np.ndarray, right_gray: np.ndarray, max_disp: int = 32):
    """``D^r`` by OpenCV StereoSGBM with the right view as reference (both views mirrored)."""
    import cv2

    def u8(a):
        return np.ascontiguousarray(np.clip(a * 255 + 0.5, 0, 255).astype(np.uint8))

    matcher = cv2.StereoSGBM_create(
        minDisparity=0, numDisparities=max_disp, blockSize=5, P1=8 * 25, P2=32 * 25,
        uniquenessRatio=5, speckleWindowSize=50, speckleRange=2, disp12MaxDiff=1,
        mode=cv2.STEREO_SGBM_MODE_SGBM,
    )  # fmt: skip
    d = matcher.compute(u8(right_gray[:, ::-1]), u8(left_gray[:, ::-1]))[:, ::-1] / 16.0
    d = d.astype(np.float32)
    d[d < 0] = np.nan
    return d


_MATCHERS: dict = {}


ADAPT_STEPS = 400  # evstereo adapt's default (AdaptConfig.steps)


def predicted_disparity(source, left, right_gray, events, t_us, window_ms=WINDOW_MS):
    """``(D^r, D^l or None, label)`` of a disparity source: ``model:<name>`` (a stereo model,
    or ``edge-sgbm``, on the events of ``[t - window, t)``), ``adapt:<name>`` (that model
    first adapted by ``evstereo adapt``'s defaults, no time budget, on this frame's own left
    image and events before ``t``, no ground truth: what a user does before aligning) or
    ``sgbm`` (needs the right gray frame)."""
    from evstereo.apps.edi import to_gray

    if source.startswith("adapt:"):
        from evstereo.train.adapt import AdaptConfig, AdaptSample, adapt

        name = source.removeprefix("adapt:")
        config = AdaptConfig(steps=ADAPT_STEPS, minutes=None)
        pipe = adapt(name, [AdaptSample(left, events, t_us)], config,
                     progress=False).pipeline  # fmt: skip
        window = events.window(t_us - round(window_ms * 1e3), t_us)
        d_left, d_right = pipe.predict(left, window, t_end_us=t_us, window_ms=window_ms)
        label = f"{name} adapted on the frame ({ADAPT_STEPS} steps; {pipe.describe()})"
        return d_right, d_left, label
    if source == "sgbm":
        gray_right = np.power(np.clip(right_gray / 0.8, 0, 1), 1 / 2.2)
        return sgbm_right_disparity(to_gray(left), gray_right), None, "OpenCV StereoSGBM"
    if source.startswith("model:"):
        from evstereo.eval.matcher import build_matcher

        name = source.removeprefix("model:")
        if name not in _MATCHERS:
            _MATCHERS[name] = build_matcher(name)
        matcher = _MATCHERS[name]
        window = events.window(t_us - round(window_ms * 1e3), t_us)
        d_left, d_right = matcher.predict(left, window, t_end_us=t_us, window_ms=window_ms)
        return d_right, d_left, f"{name} ({matcher.describe()})"
    raise ValueError(
        f"--disparity-source must be sgbm, model:<name> or adapt:<name>, got {source!r}"
    )


@dataclasses.dataclass(frozen=True)
class CoveredFrame:
    """One left frame whose exposure the right events cover, with what the benchmark reads."""

    events: object  # the sequence's right events (evstereo.events.Events)
    sharp: np.ndarray  # (H, W, 3) float in [0, 1]
    blurred: np.ndarray  # (H, W, 3) float32 in [0, 1]
    d_true: np.ndarray  # (H, W) ground-truth D^r, NaN invalid
    right_gray: np.ndarray  # the right sensor's gray frame (simulator ground truth)
    t_us: int  # the frame time
    t_start: int  # exposure start, us
    t_end: int  # exposure end, us (exclusive)
    span: tuple[int, int]  # the half-open span the events were recorded over
    d_true_left: np.ndarray | None = None  # (H, W) ground-truth D^l
    motion_px: float = float("nan")  # the fastest image motion during the exposure
    sequence: int = 0  # the sequence's index (its file seq_<index>.h5)
    subframe_t_us: np.ndarray | None = None  # the right camera's sub-frame times


def covered_frames(data: Path):
    """The :class:`CoveredFrame` of every ``seq_*.h5`` of an ``evstereo simulate`` folder, in
    order; frames whose exposure the events do not cover are left out."""
    import h5py

    from evstereo.events.io.dsec import read_dsec

    for path in sorted(Path(data).glob("seq_*.h5")):
        events = read_dsec(path)
        with h5py.File(path, "r") as f:
            frame_t = f["frame_t_us"][:]
            t_start, t_end = f["left/exposure_start_us"][:], f["left/exposure_end_us"][:]
            subframes = f["right/subframe_t_us"][:]
            last_t = int(subframes[-1])
            speed = float(f.attrs.get("max_speed_px_s", np.nan))
            for k in range(len(frame_t)):
                if t_start[k] < 0 or t_end[k] > last_t:
                    continue
                yield CoveredFrame(
                    events=events,
                    sharp=f["left/sharp"][k] / 255.0,
                    blurred=(f["left/blurred"][k] / 255.0).astype(np.float32),
                    d_true=f["disparity/right"][k],
                    right_gray=f["right/gray"][k],
                    t_us=int(frame_t[k]),
                    t_start=int(t_start[k]),
                    t_end=int(t_end[k]),
                    span=(0, last_t + 1),
                    d_true_left=f["disparity/left"][k],
                    motion_px=speed * (int(t_end[k]) - int(t_start[k])) * 1e-6,
                    sequence=int(path.stem.removeprefix("seq_")),
                    subframe_t_us=subframes,
                )


def metrics(sharp, image, mask=None):
    """``(psnr, ssim, psnr_y)`` of an image against the sharp frame (both ``(H, W, 3)`` in
    [0, 1]) over ``mask`` (None: every pixel)."""
    from evstereo.eval.image_metrics import image_quality

    q = image_quality(sharp, image, mask)
    return q["psnr"], q["ssim"], q["psnr_y"]


def alignments(events, d_left_true, d_right_true, d_left_pred, d_right_pred, exposure, blurred):
    """The event sets of the rows (name -> events on the left grid) and of the ablation;
    ``exposure`` (the exposure's events) and ``blurred`` feed the refinement."""
    from evstereo.apps import (
        align_events,
        align_events_from_left_disparity,
        consistent_right_disparity,
        gather_events_to_left,
        gather_events_to_left_fattened,
        gather_events_to_left_subpixel,
        refine_right_disparity,
        visible_in_right,
    )
    from evstereo.apps.align import DEFAULT_FATTEN_PX

    refined = refine_right_disparity(d_right_pred, exposure, blurred)
    seen_true = visible_in_right(d_left_true, d_right_true)
    seen_pred = visible_in_right(d_left_pred, d_right_pred)

    def whole(ev):  # an event set without weights: every event counts 1
        return ev, None

    rows = {
        "unaligned": whole(events),
        "ground_truth": gather_events_to_left_fattened(events, d_left_true, d_right_true),
        "predicted": gather_events_to_left_fattened(events, d_left_pred, d_right_pred),
        "predicted_unfattened": gather_events_to_left_subpixel(
            events, d_left_pred, visible=seen_pred),
        "predicted_nearest": whole(gather_events_to_left(events, d_left_pred, visible=seen_pred)),
        "predicted_all_pixels": gather_events_to_left_subpixel(events, d_left_pred),
        "predicted_bounded": None,  # the predicted row's events, EDI's correction bounded
        "predicted_push": whole(align_events(events, d_right_pred)),
        "predicted_push_lr_checked": whole(align_events(
            events, consistent_right_disparity(d_right_pred, d_left_pred, threshold_px=LR_CHECK_PX)
        )),
        "predicted_refined_push_lr_checked": whole(align_events(
            events, consistent_right_disparity(refined, d_left_pred, threshold_px=LR_CHECK_PX)
        )),
    }  # fmt: skip
    rows["predicted_bounded"] = rows["predicted"]
    d_r = d_right_true
    pushed = (
        align_events(events, d_r)
        if d_r is not None
        else align_events_from_left_disparity(events, d_left_true)
    )
    nearest = whole(gather_events_to_left(events, d_left_true, visible=seen_true))
    causes = {  # name -> (events and weights, correction bound, lin-log response?)
        "push by D^r": (whole(pushed), None, True),
        "pull by D^l (nearest pixel), every pixel": (
            whole(gather_events_to_left(events, d_left_true)), None, True),
        "pull by D^l (nearest pixel), pixels the right camera sees": (nearest, None, True),
        "pull by D^l between the two nearest pixels, pixels seen": (
            gather_events_to_left_subpixel(events, d_left_true, visible=seen_true), None, True),
        f"the same, foreground fattened by {DEFAULT_FATTEN_PX} px first (now)": (
            rows["ground_truth"], None, True),
        "the same, pure log response (EDI's model)": (rows["ground_truth"], None, False),
        "nearest pixel and pure log response (before this work)": (nearest, None, False),
        "now, correction bounded to 0.6": (rows["ground_truth"], MAX_LOG_CORRECTION, True),
    }  # fmt: skip
    sensitivity = {  # how accurate D^l must be: the truth spoiled in known ways (lin-log, c)
        name: (gather_events_to_left_subpixel(events, d, visible=visible_in_right(d)), None, True)
        for name, d in spoiled_disparities(d_left_true, seed=int(events.t[-1]) % 1000).items()
    }
    oracle = seen_pred & (np.abs(d_left_pred - d_left_true) < 1.0)
    sensitivity["predicted D^l, only where within 1 px of the truth (an oracle mask)"] = (
        gather_events_to_left_subpixel(events, d_left_pred, visible=oracle), None, True)  # fmt: skip
    return rows, causes, sensitivity


SLICES = 16
LUMINANCE_BOUND = (
    "bound of luminance-only deblurring: the sharp luminance, the blurred colour ratios"
)


def time_resolved_sets(events, t_s, t_e, disparity_at) -> dict:
    """Two uses of the true disparity *during* the exposure (the content moves 8-20 px in it):
    each of :data:`SLICES` equal parts of the exposure pulled by its own middle's ``D^l`` and
    ``D^r``, and every left pixel pulled by the nearest surface that covers it at any of those
    times (the largest ``D^l``). ``disparity_at(t_us, view)`` gives the true map at a time."""
    from evstereo.apps import gather_events_to_left_subpixel, visible_in_right
    from evstereo.events import Events

    edges = np.linspace(t_s, t_e, SLICES + 1).round().astype(np.int64)
    mids = (edges[:-1] + edges[1:]) // 2
    parts, weights, lefts = [], [], []
    for a, b, t in zip(edges[:-1], edges[1:], mids, strict=True):
        d_l, d_r = disparity_at(int(t), "left"), disparity_at(int(t), "right")
        ev, w = gather_events_to_left_subpixel(events.window(int(a), int(b)), d_l,
                                               visible=visible_in_right(d_l, d_r))  # fmt: skip
        parts.append(ev)
        weights.append(w)
        lefts.append(d_l)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns stay NaN
        nearest = np.nanmax(np.stack(lefts), axis=0)
    sliced = (Events.concatenate(parts), np.concatenate(weights))
    covering = gather_events_to_left_subpixel(events, nearest, visible=visible_in_right(nearest))
    return {
        f"true D^l and D^r of each 1/{SLICES} of the exposure, each part by its own": (
            sliced, None, True),
        "true D^l, the nearest surface covering the pixel during the exposure": (
            covering, None, True),
    }  # fmt: skip


def ideal_sets(ideal_events, seen) -> dict:
    """EDI's own ceiling: events of the *left* view itself (no alignment), and the same with
    the left pixels the right camera does not see (``seen`` False) left without events."""
    return {
        "ideal: events of the left view itself (no alignment)": ((ideal_events, None), None, True),
        "ideal, the pixels the right camera does not see left without events": (
            (ideal_events.select(seen[ideal_events.y, ideal_events.x]), None), None, True),
    }  # fmt: skip


def rendered_left_events(config, frame: CoveredFrame):
    """The events an event camera in the *left* camera's place would have recorded over the
    same sub-frames (the simulator's photometry and preset, another seed)."""
    from evstereo.events import Events
    from evstereo.sim.dataset import sequence_seeds
    from evstereo.sim.render import render_view
    from evstereo.sim.scene import generate_scene
    from evstereo.sim.simulator import EventSimulator

    rig = config.make_rig()
    rng, events_seed = sequence_seeds(config.seed, frame.sequence)
    scene = generate_scene(config.family, rig, rng)
    times = frame.subframe_t_us[frame.subframe_t_us <= frame.t_end]
    sim = EventSimulator.from_preset(config.event_preset, rig.height, rig.width,
                                     seed=events_seed + 1)  # fmt: skip
    parts = []
    for j, t_us in enumerate(times):
        view = render_view(scene, rig, t_us * 1e-6, camera="left",
                           supersample=config.right_supersample, color=False)  # fmt: skip
        image = config.photometry.right_response(view.image)
        if j == 0:
            sim.reset(image, int(t_us))
        else:
            ev = sim.step(image, int(t_us))
            if len(ev):
                parts.append(ev)
    return Events.concatenate(parts)


def rendered_disparity(config, sequence: int):
    """``disparity_at(t_us, view)`` of a synthetic sequence, rendered again from its scene."""
    from evstereo.sim.dataset import sequence_seeds
    from evstereo.sim.render import disparity_of, render_view
    from evstereo.sim.scene import generate_scene

    rig = config.make_rig()
    scene = generate_scene(config.family, rig, sequence_seeds(config.seed, sequence)[0])

    def disparity_at(t_us: int, view: str) -> np.ndarray:
        depth = render_view(scene, rig, t_us * 1e-6, camera=view, supersample=1).depth_m
        return disparity_of(depth, rig)

    return disparity_at


NOISE_PX = (0.25, 0.5, 1.0, 2.0)
FATTEN_PX = (1, 2, 4)


def spoiled_disparities(d_left: np.ndarray, seed: int = 0) -> dict[str, np.ndarray]:
    """The true ``D^l`` and the same spoiled as a stereo net spoils it: smooth noise (a Gaussian field,
    4 px correlation, of the given standard deviation) and fattened foreground
    (:func:`evstereo.apps.fatten_foreground`: each pixel takes the largest disparity within
    ``k`` px on its row, so near objects spill over the background by ``k`` px, the typical
    error at object borders)."""
    import cv2

    from evstereo.apps import fatten_foreground

    rng = np.random.default_rng(seed)
    out = {"true D^l, visibility from D^l alone (this table's reference)": d_left}
    field = cv2.GaussianBlur(rng.standard_normal(d_left.shape).astype(np.float32), (0, 0), 4.0)
    field /= field.std()
    for sigma in NOISE_PX:
        out[f"true D^l + smooth noise, std {sigma:g} px"] = d_left + sigma * field
    for k in FATTEN_PX:
        out[f"true D^l, foreground fattened by {k} px"] = fatten_foreground(d_left, k)
    return out


def score(scores, key, sharp, image, c_used=np.nan, mask=None):
    scores.setdefault(key, []).append((*metrics(sharp, image, mask), c_used))


def deblur_all(scores, causes, data_name, sharp, blurred, rows, cause_sets, t_s, t_e, span,
               gain=1.0, mask=None, sensitivity=None, spoiled=None, contrast=None):  # fmt: skip
    """Deblur with every row's events in every c mode (:data:`MODES`) and with the ablation's;
    ``gain`` is the event sensor's intensity per unit of the left camera's linear luminance,
    ``mask`` the pixels scored."""
    from evstereo.apps import deblur
    from evstereo.apps.edi_response import LinLogResponse

    sensor = LinLogResponse(gain=gain)
    score(scores, (data_name, "blurred_input", "-"), sharp, blurred, mask=mask)
    for name, (ev, weights) in rows.items():
        for mode, (c, lin_log) in MODES.items():
            bound = MAX_LOG_CORRECTION if name.endswith("_bounded") else None
            out, c_used = deblur(blurred, ev, t_s, t_e, c=c, span_us=span, weights=weights,
                                 max_log_correction=bound,
                                 response=sensor if lin_log else None)  # fmt: skip
            score(scores, (data_name, name, mode), sharp, out[0], c_used, mask)
    if contrast is not None:
        ev, weights = rows["ground_truth"]
        for name, options in CONTRAST_SETTINGS.items():
            options = {"c": None, **options}
            out, c_used = deblur(blurred, ev, t_s, t_e, span_us=span, weights=weights, **options)
            score(contrast, (data_name, name, "searched" if options["c"] is None else "fixed"),
                  sharp, out[0], c_used, mask)  # fmt: skip
    for table_scores, sets in ((causes, cause_sets), (sensitivity, spoiled or {})):
        for name, ((ev, weights), bound, lin_log) in sets.items():
            out, c_used = deblur(blurred, ev, t_s, t_e, c=THRESHOLD, span_us=span,
                                 weights=weights, max_log_correction=bound,
                                 response=sensor if lin_log else None)  # fmt: skip
            score(table_scores, (data_name, name, "sensor" if lin_log else "threshold"), sharp,
                  out[0], c_used, mask)  # fmt: skip


def synthetic_deblurring(args, scores, causes, sensitivity, contrast, tmp, progress):
    from evstereo.apps import visible_in_right
    from evstereo.config import load_config
    from evstereo.eval.image_metrics import luminance_only_bound
    from evstereo.sim.dataset import SimConfig, generate_dataset

    config = dataclasses.replace(load_config(SimConfig, args.config), **OVERRIDES)
    if args.seed is not None:  # the scenes are rendered again from the config (ideal events)
        config = dataclasses.replace(config, seed=args.seed)
    data = Path(tmp) / "blur"
    generate_dataset(config, data, sequences=args.sequences, seed=args.seed)
    motions, errors, example = [], [], None
    for fr in covered_frames(data):
        d_pred, d_pred_left, label = predicted_disparity(
            args.disparity_source, fr.blurred, fr.right_gray, fr.events, fr.t_us
        )
        valid = np.isfinite(fr.d_true_left)
        errors.append(np.abs(d_pred_left[valid] - fr.d_true_left[valid]))
        rows, cause_sets, spoiled = alignments(
            fr.events, fr.d_true_left, fr.d_true, d_pred_left, d_pred,
            fr.events.window(fr.t_start, fr.t_end), fr.blurred)  # fmt: skip
        spoiled.update(time_resolved_sets(fr.events, fr.t_start, fr.t_end,
                                          rendered_disparity(config, fr.sequence)))  # fmt: skip
        spoiled.update(ideal_sets(rendered_left_events(config, fr),
                                  visible_in_right(fr.d_true_left, fr.d_true)))  # fmt: skip
        score(sensitivity, ("synthetic", LUMINANCE_BOUND, "-"), fr.sharp,
              luminance_only_bound(fr.blurred, fr.sharp))  # fmt: skip
        deblur_all(scores, causes, "synthetic", fr.sharp, fr.blurred, rows, cause_sets,
                   fr.t_start, fr.t_end, fr.span, gain=config.right_gain / config.left_gain,
                   sensitivity=sensitivity, spoiled=spoiled, contrast=contrast)  # fmt: skip
        motions.append(fr.motion_px)
        if example is None:
            example = (fr.sharp, fr.blurred, rows, fr.t_start, fr.t_end, fr.span,
                       config.right_gain / config.left_gain)  # fmt: skip
        progress("synthetic frame")
    return {
        "name": "synthetic",
        "data": f"{config.name} (exposure {config.exposure_ms:g} ms, fps {config.fps:g}, lead "
        f"{config.lead_ms:g} ms), {args.sequences} sequences, seed "
        f"{args.seed if args.seed is not None else config.seed}",
        "motion_px": [round(m, 1) for m in motions],
        "disparity_epe_px": round(float(np.concatenate(errors).mean()), 3) if errors else None,
        "predicted_source": label if errors else None,
    }, example


def real_deblurring(args, scores, causes, sensitivity, contrast, progress):
    from evstereo.apps import visible_in_right
    from evstereo.eval.image_metrics import luminance_only_bound
    from evstereo.eval.real_blur import build_blur_case
    from evstereo.sim.moving_image import events_of_moving_image

    motions, errors = [], []
    scenes = [s for s in REAL_SCALES if (args.data / s).is_dir()]
    for scene in scenes:
        case = build_blur_case(args.data / scene, REAL_SCALES[scene], blur_px=args.blur_px)
        f = case.t_ref_us
        sharp, dl, dr = case.sharp_at(f), case.disparity_at(f), case.disparity_at(f, "right")
        d_pred, d_pred_left, label = predicted_disparity(
            args.disparity_source, case.blurred, None, case.events, f
        )
        valid = np.isfinite(dl)
        errors.append(np.abs(d_pred_left[valid] - dl[valid]))
        rows, cause_sets, spoiled = alignments(
            case.events, dl, dr, d_pred_left, d_pred,
            case.events.window(case.t_start_us, case.t_end_us), case.blurred)  # fmt: skip
        spoiled.update(time_resolved_sets(case.events, case.t_start_us, case.t_end_us,
                                          case.disparity_at))  # fmt: skip
        spoiled.update(ideal_sets(events_of_moving_image(case.pair.left, case.path, seed=1),
                                  visible_in_right(dl, dr)))  # fmt: skip
        score(sensitivity, ("real", LUMINANCE_BOUND, "-"), sharp,
              luminance_only_bound(case.blurred, sharp), mask=case.content_mask())  # fmt: skip
        deblur_all(scores, causes, "real", sharp, case.blurred, rows, cause_sets,
                   case.t_start_us, case.t_end_us, (0, case.t_end_us),
                   mask=case.content_mask(), sensitivity=sensitivity, spoiled=spoiled,
                   contrast=contrast)  # fmt: skip
        motions.append(case.motion_px)
        progress(f"real {scene}")
    return {
        "name": "real",
        "data": f"{', '.join(scenes)} at {', '.join(f'{REAL_SCALES[s]:.3f}' for s in scenes)} of "
        f"full size; left blurred along a {args.blur_px:g} px pan over a 200 ms exposure, right "
        "events of the real right image along the same pan (event preset clean); scored on the "
        "pixels that show the real image throughout the exposure (the pan's reflected border "
        "strip left out, for every row)",
        "motion_px": [round(m, 1) for m in motions],
        "disparity_epe_px": round(float(np.concatenate(errors).mean()), 3) if errors else None,
        "predicted_source": label if errors else None,
    }


def interpolation_rows(args, tmp, progress):
    """PSNR/SSIM of the middle frame rebuilt from its two neighbours (synthetic and real)."""
    from evstereo.apps import (
        gather_events_to_left,
        gather_events_to_left_subpixel,
        interpolate,
        visible_in_right,
    )
    from evstereo.config import load_config
    from evstereo.sim.dataset import SimConfig, generate_dataset

    scores: dict = {}

    def run(name, f0, f1, t0, t1, truth, t_mid, events, dl, dr, d_pred_left, d_pred_right, span,
            mask=None):  # fmt: skip
        blend = (1 - (t_mid - t0) / (t1 - t0)) * f0 + (t_mid - t0) / (t1 - t0) * f1
        score(scores, (name, "linear_blend", "-"), truth, blend, mask=mask)
        sets = {
            "unaligned": (events, None),
            "ground_truth": gather_events_to_left_subpixel(
                events, dl, visible=visible_in_right(dl, dr)
            ),
            "predicted": gather_events_to_left_subpixel(
                events, d_pred_left, visible=visible_in_right(d_pred_left, d_pred_right)
            ),
            "predicted_nearest": (gather_events_to_left(
                events, d_pred_left, visible=visible_in_right(d_pred_left, d_pred_right)
            ), None),
        }  # fmt: skip
        for label, (ev, weights) in sets.items():
            for mode, c in (("fitted", None), ("threshold", THRESHOLD)):
                out, c_used = interpolate(f0, f1, t0, t1, ev, [t_mid], c=c, span_us=span,
                                          weights=weights)  # fmt: skip
                score(scores, (name, label, mode), truth, out[0], c_used, mask)

    config = load_config(SimConfig, INTERP_CONFIG)
    data = Path(tmp) / "interp"
    generate_dataset(config, data, sequences=args.sequences, seed=args.seed)
    import h5py

    from evstereo.events.io.dsec import read_dsec

    for path in sorted(data.glob("seq_*.h5")):
        events = read_dsec(path)
        with h5py.File(path, "r") as f:
            t = f["frame_t_us"][:]
            sharp = f["left/sharp"][:] / 255.0
            dl, dr = f["disparity/left"][0], f["disparity/right"][0]
            last = int(f["right/subframe_t_us"][-1])
        d_pred, d_pred_left, _ = predicted_disparity(
            args.disparity_source, sharp[0].astype(np.float32), None, events, int(t[0])
        )
        run("synthetic", sharp[0], sharp[2], int(t[0]), int(t[2]), sharp[1], int(t[1]), events,
            dl, dr, d_pred_left, d_pred, (0, last + 1))  # fmt: skip
        progress("interpolation, synthetic")
    if args.data is not None:
        from evstereo.eval.real_blur import build_blur_case

        for scene in [s for s in REAL_SCALES if (args.data / s).is_dir()]:
            case = build_blur_case(args.data / scene, REAL_SCALES[scene], blur_px=args.blur_px)
            t0, t1 = case.t_start_us, case.t_end_us - 1
            t_mid = (t0 + t1) // 2
            dl, dr = case.disparity_at(t0), case.disparity_at(t0, "right")
            f0 = case.sharp_at(t0)
            d_pred, d_pred_left, _ = predicted_disparity(
                args.disparity_source, f0, None, case.events, t0
            )
            run("real", f0, case.sharp_at(t1), t0, t1, case.sharp_at(t_mid), t_mid, case.events,
                dl, dr, d_pred_left, d_pred, (0, case.t_end_us), case.content_mask())  # fmt: skip
            progress(f"interpolation, real {scene}")
    return table(scores)


def table(scores) -> list[dict]:
    rows = []
    for (data, name, mode), values in scores.items():
        v = np.array(values, dtype=np.float64)
        rows.append({
            "data": data,
            "events": name,
            "c_mode": mode,
            "psnr": round(float(v[:, 0].mean()), 3),
            "ssim": round(float(v[:, 1].mean()), 4),
            "psnr_y": round(float(v[:, 2].mean()), 3),
            "c_mean": None if mode == "-" else round(float(np.nanmean(v[:, 3])), 4),
            "frames": len(values),
        })  # fmt: skip
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sequences", type=int, default=8)
    parser.add_argument(
        "--config",
        type=Path,
        default=CONFIG,
        help="the blur-heavy synthetic set (configs/sim/synth-blur-val.yaml for choices)",
    )
    parser.add_argument(
        "--name", default="alignment", help="the result pages' file stem under --out-dir"
    )
    parser.add_argument("--no-interpolation", action="store_true",
                        help="leave out the interpolation table")  # fmt: skip
    parser.add_argument("--seed", type=int, default=None, help="default: the config's")
    parser.add_argument(
        "--disparity-source",
        default="model:default",
        help="sgbm, model:<name> (a stereo model, or edge-sgbm), or adapt:<name> (the model "
        "adapted on each frame's own left image and events first, no ground truth)",
    )
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder of Middlebury scenes (real pairs); none: synthetic only")  # fmt: skip
    parser.add_argument("--blur-px", type=float, default=16.0, help="pan during the exposure")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "results")
    parser.add_argument("--images", type=Path, default=None, help="write docs pictures here")
    args = parser.parse_args(argv)

    from evstereo.progress import make_progress

    start = time.time()
    scores: dict = {}
    causes: dict = {}
    sensitivity: dict = {}
    contrast: dict = {}
    total = (1 if args.no_interpolation else 2) * args.sequences + (
        (1 if args.no_interpolation else 2) * len(REAL_SCALES) if args.data is not None else 0
    )
    with tempfile.TemporaryDirectory() as tmp, make_progress() as bar:
        task = bar.add_task("alignment", total=total)

        def progress(label: str) -> None:
            bar.update(task, advance=1, description=label)

        datasets = []
        synthetic, example = synthetic_deblurring(args, scores, causes, sensitivity, contrast,
                                                  tmp, progress)  # fmt: skip
        datasets.append(synthetic)
        if args.data is not None:
            datasets.append(real_deblurring(args, scores, causes, sensitivity, contrast,
                                            progress))  # fmt: skip
        interpolation = [] if args.no_interpolation else interpolation_rows(args, tmp, progress)
    command = "uv run python scripts/results_alignment.py " + " ".join(
        "MIDDLEBURY_DIR" if prev == "--data" else arg
        for prev, arg in zip(["", *(argv or sys.argv[1:])], argv or sys.argv[1:], strict=False)
    )  # the real pairs' folder is the user's own
    result = {
        "metric": "mean over frames of PSNR (dB) / SSIM of EDI's frame at the exposure middle "
        "against the sharp left frame",
        "command": command.strip(),
        "seconds": round(time.time() - start, 1),
        "datasets": datasets,
        "rows": table(scores),
        "causes": table(causes),
        "sensitivity": table(sensitivity),
        "contrast": table(contrast),
        "interpolation": interpolation,
    }
    write_results(args.out_dir, result, args.name)
    if args.images is not None and example is not None:
        write_images(args.images, example)
    print(json.dumps(result, indent=2))
    return 0


def gains(rows: list[dict], data: str, mode: str, key: str = "psnr") -> dict[str, float]:
    """Gain in ``key`` (``psnr`` or ``psnr_y``) over the blurred input of every row of one
    data set and c mode."""
    base = next(r[key] for r in rows if r["data"] == data and r["events"] == "blurred_input")
    return {r["events"]: r[key] - base for r in rows
            if r["data"] == data and r["c_mode"] == mode}  # fmt: skip


def summary_lines(result: dict) -> list[str]:
    """One line per data set and c mode: the true-aligned gain, the predicted one and their
    ratio, in RGB and in luminance PSNR."""
    lines = []
    for d in result["datasets"]:
        for mode in MODES:
            parts = []
            for key, label in (("psnr", "RGB"), ("psnr_y", "luminance")):
                g = gains(result["rows"], d["name"], mode, key)
                if "ground_truth" not in g:
                    continue
                share = (f", {100 * g['predicted'] / g['ground_truth']:.0f} % of it"
                         if g["ground_truth"] > 0 else "")  # fmt: skip
                parts.append(f"{label}: true alignment {g['ground_truth']:+.2f} dB, predicted "
                             f"{g['predicted']:+.2f} dB{share}")  # fmt: skip
            if parts:
                lines.append(f"* {d['name']}, c {mode}: " + "; ".join(parts) + ".")
    return lines


def _psnr_and_gains(row: dict, rows: list[dict]) -> str:
    """``PSNR | gain | PSNR Y | gain Y`` cells of ``row`` against its data's blurred input."""
    base = next(b for b in rows if b["data"] == row["data"] and b["events"] == "blurred_input")
    return (
        f"{row['psnr']:.2f} | {row['psnr'] - base['psnr']:+.2f} | {row['psnr_y']:.2f} | "
        f"{row['psnr_y'] - base['psnr_y']:+.2f}"
    )


def write_results(out_dir: Path, result: dict, name: str = "alignment") -> None:
    from evstereo.apps.align import DEFAULT_FATTEN_PX
    from evstereo.fileio import write_text_atomic

    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / f"{name}.json", json.dumps(result, indent=2) + "\n")
    lines = [
        "<!-- written by scripts/results_alignment.py; do not edit by hand -->",
        "",
        "## Alignment: EDI and interpolation with unaligned, predicted and true-aligned events"
        + (
            ""
            if name == "alignment"
            else f" ({name}" + (": the validation set, for choices" if "val" in name else "") + ")"
        ),
        "",
        f"{result['metric']}; `PSNR Y` is the PSNR of the luminance alone (the event camera is "
        f"monochrome). Run time {result['seconds']} s on the shared 2-core machine under load.",
        "",
        "```bash",
        result["command"],
        "```",
        "",
    ]
    for d in result["datasets"]:
        lines.append(
            f"* **{d['name']}**: {d['data']}; motion during the exposure (px): "
            f"{', '.join(f'{m:g}' for m in d['motion_px'])}; the predicted D^l's EPE "
            f"{d['disparity_epe_px']} px"
            + (f" ({d['predicted_source']})." if d.get("predicted_source") else ".")
        )
    lines += ["", "| data | events | c | PSNR (dB) | gain (dB) | PSNR Y (dB) | gain Y (dB) | "
              "SSIM | mean c | frames |", "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in result["rows"]:
        gain = gains(result["rows"], r["data"], r["c_mode"]).get(r["events"], 0.0)
        gain_y = gains(result["rows"], r["data"], r["c_mode"], "psnr_y").get(r["events"], 0.0)
        c_mean = "-" if r["c_mean"] is None else f"{r['c_mean']:.3f}"
        dash = r["c_mode"] == "-"
        lines.append(
            f"| {r['data']} | {r['events']} | {r['c_mode']} | {r['psnr']:.2f} | "
            f"{'-' if dash else f'{gain:+.2f}'} | {r['psnr_y']:.2f} | "
            f"{'-' if dash else f'{gain_y:+.2f}'} | {r['ssim']:.4f} | {c_mean} | {r['frames']} |"
        )
    lines += ["", *summary_lines(result)]
    lines += ["", "### What each alignment fix is worth (true disparity, c = 0.2)", "",
              "| data | alignment | response | PSNR (dB) | PSNR Y (dB) | SSIM | frames |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in result["causes"]:
        response = "lin-log" if r["c_mode"] == "sensor" else "log"
        lines.append(f"| {r['data']} | {r['events']} | {response} | {r['psnr']:.2f} | "
                     f"{r['psnr_y']:.2f} | {r['ssim']:.4f} | {r['frames']} |")  # fmt: skip
    lines += ["", "### The contrast c without the sensor's threshold (true alignment, log response)",
              "", "| data | c | PSNR (dB) | gain (dB) | PSNR Y (dB) | gain Y (dB) | mean c | frames |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in result.get("contrast", []):
        lines.append(f"| {r['data']} | {r['events']} | {_psnr_and_gains(r, result['rows'])} | "
                     f"{r['c_mean']:.3f} | {r['frames']} |")  # fmt: skip
    lines += ["", "### How accurate the disparity must be (the truth spoiled or used over time; lin-log, c = 0.2)", "",
              "| data | disparity | PSNR (dB) | gain (dB) | PSNR Y (dB) | gain Y (dB) | frames |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in result.get("sensitivity", []):
        lines.append(f"| {r['data']} | {r['events']} | {_psnr_and_gains(r, result['rows'])} | "
                     f"{r['frames']} |")  # fmt: skip
    if result["interpolation"]:
        lines += ["", "### Interpolation: the middle frame from its two neighbours", "",
                  "| data | events | c | PSNR (dB) | PSNR Y (dB) | SSIM | frames |",
                  "|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in result["interpolation"]:
            lines.append(f"| {r['data']} | {r['events']} | {r['c_mode']} | {r['psnr']:.2f} | "
                         f"{r['psnr_y']:.2f} | {r['ssim']:.4f} | {r['frames']} |")  # fmt: skip
    lines.append(
        "\nc modes: `searched` searches c per frame (energy `tv+edge`) with EDI's pure log "
        "response (nothing known about the sensor); `threshold` uses the simulator's nominal "
        f"contrast threshold c = {THRESHOLD:g} with the pure log response; `sensor` uses that "
        "threshold and the sensor's lin-log response (`LinLogResponse`: linear below the knee "
        "20/255, the cameras' gain ratio of the data). `fitted` fits c to the two key frames. "
        "`linear_blend` is the two key frames mixed by time (the floor of interpolation). "
        "`ground_truth` and `predicted` pull each left pixel's events from the two right pixels "
        "around its partner (`gather_events_to_left_subpixel`), the pixels the right camera "
        "sees; `predicted_nearest` from the nearest one. For deblurring, `ground_truth` and "
        f"`predicted` first give each pixel the largest disparity within {DEFAULT_FATTEN_PX} px "
        "on its row (`fatten_foreground`, chosen on validation data: "
        "`scripts/tune_alignment_fatten.py`), `predicted_unfattened` does not; the "
        "interpolation rows do not fatten. "
        f"`*_bounded` rows bound EDI's per-pixel correction to {MAX_LOG_CORRECTION:g} in log "
        "units (`max_log_correction`)."
    )
    write_text_atomic(out_dir / f"{name}.md", "\n".join(lines) + "\n")


def write_images(folder: Path, example) -> None:
    """Pictures for docs/applications.md (each a few tens of KB)."""
    from evstereo.apps import deblur
    from evstereo.apps.edi_response import LinLogResponse
    from evstereo.viz import render_events, save_png

    sharp, blurred, variants, t_s, t_e, span, gain = example
    sensor = LinLogResponse(gain=gain)
    folder.mkdir(parents=True, exist_ok=True)
    mid = t_s + (t_e - t_s) // 2

    def drawn(name):  # each event once: the heavier of a pulled event's two copies
        ev, w = variants[name]
        ev = ev if w is None else ev.select(w >= 0.5)
        return ev.window(mid - 10_000, mid + 10_000)

    gap = np.full((sharp.shape[0], 4, 3), 1.0)
    overlay = [render_events(drawn(k), background=sharp) / 255.0
               for k in ("unaligned", "ground_truth")]  # fmt: skip
    save_png(folder / "alignment.png", np.concatenate([overlay[0], gap, overlay[1]], axis=1))

    def edi(name, **kw):
        ev, w = variants[name]
        return deblur(blurred, ev, t_s, t_e, c=THRESHOLD, span_us=span, weights=w,
                      response=sensor, **kw)[0]  # fmt: skip

    tiles = [blurred, *(edi(n)[0] for n in ("unaligned", "predicted", "ground_truth")), sharp]
    row = []
    for tile in tiles:
        row += [tile, gap]
    save_png(folder / "edi.png", np.concatenate(row[:-1], axis=1))
    row = []
    for frame in edi("ground_truth", num_frames=5):
        row += [frame, gap]
    save_png(folder / "edi_frames.png", np.concatenate(row[:-1], axis=1))


if __name__ == "__main__":
    sys.exit(main())
