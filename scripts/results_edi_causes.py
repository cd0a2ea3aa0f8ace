"""What limits EDI with aligned events: one change at a time, on the real-pair blur cases.

Each case (:mod:`evstereo.eval.real_blur`: the real left image blurred along a pan, the right
events of the real right image along the same pan) is deblurred with the events aligned by the
ground truth, the way ``scripts/results_alignment.py`` does it now (each left pixel pulls the
events of the two right pixels around its partner, the pixels the right camera sees; the
sensor's threshold ``c = 0.2`` and lin-log response), and then with one thing changed:

* scoring: every pixel (the pan's reflected border strip included) instead of the pixels that
  show the real image (:meth:`~evstereo.eval.real_blur.BlurCase.content_mask`);
* alignment: the nearest right pixel instead of the two around the partner; no occlusion test;
  each eighth of the exposure aligned by the disparity of its own time;
* the sensor model: EDI's pure log response instead of the lin-log one; ``log(I + b)``;
* contrast: searched in the default range or a narrower one, instead of the threshold;
* noise: the right events from the ``noisy`` preset, with and without the correction bound;
* colour: moved onto the sharp luminance by a local linear colour model instead of EDI's
  per-pixel ratio (the event camera is monochrome);
* ``ideal``: events simulated from the *left* image itself along the same path (no alignment
  at all): what EDI can reach with this sensor, and the same with the pixels the right camera
  does not see left blurred (what holes alone cost); a sensor with threshold 0.1 beside 0.2.

Every row is scored in RGB PSNR and in luminance PSNR (the event camera is monochrome: it
cannot see a change of colour at equal luminance, so EDI restores luminance).

Writes ``docs/results/edi_causes.json`` and ``.md``.

    uv run python scripts/results_edi_causes.py --data MIDDLEBURY_DIR
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCALES = {"middlebury2003-cones": 160 / 450, "middlebury2003-teddy": 160 / 450,
          "middlebury-tsukuba": 192 / 384}  # fmt: skip
THRESHOLD = 0.2
SENSITIVE = 0.1  # a more sensitive sensor's threshold, beside the data's own
BOUND = 0.6
REFERENCE = "now: true alignment between two pixels, lin-log response, c = 0.2 (reference)"


def offset_deblur(blurred, events, weights, t_s, t_e, c, b):
    """EDI in ``log(I + b)``: ``L(f) = (B + b) / mean(exp(c E)) - b`` (linear intensity)."""
    from evstereo.apps.edi import encode, linearize, prepare_exposure

    denom = prepare_exposure(events, t_s, t_e, None, weights).mean_exp(c)[..., None]
    return encode((linearize(blurred) + b) / denom - b)


def recoloured(blurred, latent_gray, radius=4, eps=1e-4):
    """The colour of ``blurred`` moved onto a sharp linear luminance by a local linear colour
    model (each channel ``a Y + b`` fitted in ``(2 radius + 1)^2`` windows of the blurred
    frame, coefficients averaged as a guided filter does), instead of EDI's per-pixel ratio."""
    import cv2

    from evstereo.apps.edi import GRAY_WEIGHTS, encode, linearize

    def box(a):
        return cv2.blur(a, (2 * radius + 1, 2 * radius + 1), borderType=cv2.BORDER_REFLECT)

    lin = linearize(blurred)
    y = lin @ GRAY_WEIGHTS
    mean_y, var_y = box(y), box(y * y) - box(y) ** 2
    out = np.empty_like(lin)
    for k in range(3):
        mean_c = box(lin[..., k])
        a = (box(y * lin[..., k]) - mean_y * mean_c) / (var_y + eps)
        b = mean_c - a * mean_y
        out[..., k] = box(a) * latent_gray + box(b)
    return encode(out)


def calibrated_pull(events, d_left, visible, thresholds, c=THRESHOLD):
    """:func:`~evstereo.apps.gather_events_to_left_subpixel` with each event's weight also
    scaled by its *source* pixel's own threshold over ``c`` (``thresholds`` = per-pixel
    ``(C_on, C_off)``, each ``(H, W)``): EDI with every pixel's threshold calibrated."""
    from evstereo.apps import gather_events_to_left
    from evstereo.events import Events

    on, off = thresholds
    H, W = d_left.shape
    x_r = np.arange(W)[None, :] - d_left
    use = np.isfinite(x_r) & (np.floor(x_r + 0.5) >= 0) & (np.floor(x_r + 0.5) < W) & visible
    x_r = np.clip(np.where(use, x_r, 0.0), 0.0, W - 1.0)
    x0 = np.floor(x_r)
    parts, weights = [], []
    for source, share in ((x0, 1.0 - (x_r - x0)), (x0 + 1.0, x_r - x0)):
        pulled = gather_events_to_left(
            events, np.arange(W)[None, :] - source, visible=use & (share > 0)
        )
        src = source[pulled.y, pulled.x].astype(np.int64)
        own = np.where(pulled.p > 0, on[pulled.y, src], off[pulled.y, src])
        parts.append(pulled)
        weights.append(share[pulled.y, pulled.x] * own / c)
    x, y, t, p = (np.concatenate([getattr(e, k) for e in parts]) for k in "xytp")
    order = np.argsort(t, kind="stable")
    merged = Events(x=x[order], y=y[order], t=t[order], p=p[order], height=H, width=W)
    return merged, np.concatenate(weights)[order]


def right_thresholds(case, scale, preset="clean"):
    """The per-pixel ``(C_on, C_off)`` of the simulator that made ``case.events`` (the seed
    :func:`~evstereo.eval.real_blur.build_blur_case` gives it, at ``scale``)."""
    from evstereo.eval.real_cases import case_seed
    from evstereo.sim.simulator import EventSimulator

    H, W = case.pair.shape
    seed = case_seed(case.scene, "pan", preset, scale, 0)
    return EventSimulator.from_preset(preset, H, W, seed=seed).thresholds


def simulated(image, path, threshold, preset="clean", seed=1):
    """Events of ``image`` (sRGB) moving along ``path``, the preset at another threshold."""
    from evstereo.sim.moving_image import moving_frames, to_linear_luminance
    from evstereo.sim.simulator import EventSimulator

    luminance = to_linear_luminance(np.ascontiguousarray(np.asarray(image, np.float32)[:, :, ::-1]))
    sim = EventSimulator.from_preset(preset, *luminance.shape, seed=seed,
                                     threshold_on=threshold, threshold_off=threshold)  # fmt: skip
    return sim.simulate(moving_frames(luminance, path), path.t_us)


def case_results(case, noisy) -> dict:
    """``change -> deblurred image`` for one case (module docstring), and the masks."""
    from evstereo.apps import (
        deblur,
        gather_events_to_left,
        gather_events_to_left_subpixel,
        visible_in_right,
    )
    from evstereo.apps.edi import linearize
    from evstereo.apps.edi_response import LinLogResponse
    from evstereo.eval.image_metrics import luminance_only_bound
    from evstereo.events import Events

    sensor = LinLogResponse()
    f, t_s, t_e = case.t_ref_us, case.t_start_us, case.t_end_us
    dl, dr = case.disparity_at(f), case.disparity_at(f, "right")
    seen = visible_in_right(dl, dr)

    def aligned(events, d_left=dl, d_right=dr):
        return gather_events_to_left_subpixel(
            events, d_left, visible=visible_in_right(d_left, d_right)
        )

    def edi(pulled, c=THRESHOLD, response=sensor, **kw):
        events, weights = pulled if isinstance(pulled, tuple) else (pulled, None)
        return deblur(case.blurred, events, t_s, t_e, c=c, span_us=(0, t_e), weights=weights,
                      response=response, **kw)[0][0]  # fmt: skip

    truth = aligned(case.events)
    edges = np.linspace(t_s, t_e, 9).astype(np.int64)
    slices = [aligned(case.events.window(a, b), case.disparity_at((a + b) // 2),
                      case.disparity_at((a + b) // 2, "right"))
              for a, b in zip(edges[:-1], edges[1:], strict=True)]  # fmt: skip
    sliced = (Events.concatenate([ev for ev, _ in slices]), np.concatenate([w for _, w in slices]))
    ideal = simulated(case.pair.left, case.path, THRESHOLD)
    ideal_image = edi(ideal)
    sensitive_ideal = simulated(case.pair.left, case.path, SENSITIVE)
    sensitive_right = simulated(case.pair.right, case.path, SENSITIVE)
    reference = edi(truth)
    gray_blurred = case.blurred @ np.array([0.299, 0.587, 0.114])
    gray_events, gray_weights = truth
    gray_sharp = deblur(gray_blurred, gray_events, t_s, t_e, c=THRESHOLD, span_us=(0, t_e),
                        weights=gray_weights, response=sensor)[0][0]  # fmt: skip
    return {
        REFERENCE: reference,
        "the same, scored on every pixel (reflected border strip included)": (reference, "all"),
        "nearest right pixel instead of two": edi(
            gather_events_to_left(case.events, dl, visible=seen)
        ),
        "pure log response (EDI's model) instead of lin-log": edi(truth, response=None),
        "before this work: nearest pixel, pure log response": edi(
            gather_events_to_left(case.events, dl, visible=seen), response=None
        ),
        "log response in log(I + b), b = 0.01": offset_deblur(
            case.blurred, *truth, t_s, t_e, THRESHOLD, 0.01
        ),
        "c searched in [0.05, 0.8] (default), log response": edi(truth, c=None, response=None),
        "c searched in [0.1, 0.5], log response": edi(
            truth, c=None, response=None, c_range=(0.1, 0.5)
        ),
        "c searched in [0.05, 0.8], lin-log response": edi(truth, c=None),
        "correction bounded to 0.6": edi(truth, max_log_correction=BOUND),
        "every pixel's own threshold known (an oracle calibration)": edi(
            calibrated_pull(case.events, dl, seen, right_thresholds(case, SCALES[case.scene]))
        ),
        "colour from a local linear colour model instead of EDI's ratio": recoloured(
            case.blurred, linearize(gray_sharp)
        ),
        "noisy sensor": edi(aligned(noisy.events)),
        "noisy sensor, correction bounded to 0.6": edi(
            aligned(noisy.events), max_log_correction=BOUND
        ),  # fmt: skip
        "time-resolved alignment (8 slices)": edi(sliced),
        "without the occlusion test": edi(gather_events_to_left_subpixel(case.events, dl)),
        f"sensor threshold {SENSITIVE:g} instead of {THRESHOLD:g} (true alignment)": edi(
            aligned(sensitive_right), c=SENSITIVE
        ),
        "ideal: the left image's own events": ideal_image,
        "bound of luminance-only deblurring: the sharp luminance, the blurred colour ratios": (
            luminance_only_bound(case.blurred, case.sharp_at(f))
        ),
        "ideal, the pixels the right camera does not see left blurred": np.where(
            seen[..., None], ideal_image, case.blurred
        ),
        f"ideal, sensor threshold {SENSITIVE:g}": edi(sensitive_ideal, c=SENSITIVE),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, required=True, help="folder of Middlebury scenes")
    parser.add_argument("--blur-px", type=float, default=16.0)
    parser.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)

    from evstereo.eval.image_metrics import image_quality
    from evstereo.eval.real_blur import build_blur_case
    from evstereo.fileio import write_text_atomic
    from evstereo.progress import make_progress

    start = time.time()
    gains: dict[str, dict[str, list[float]]] = {}
    scenes = [s for s in SCALES if (args.data / s).is_dir()]
    with make_progress() as bar:
        task = bar.add_task("causes", total=len(scenes))
        for scene in scenes:
            case = build_blur_case(args.data / scene, SCALES[scene], blur_px=args.blur_px)
            noisy = build_blur_case(
                args.data / scene, SCALES[scene], blur_px=args.blur_px, preset="noisy"
            )
            sharp = case.sharp_at(case.t_ref_us)
            masks = {"real": case.content_mask(), "all": None}
            base = {k: image_quality(sharp, case.blurred, m) for k, m in masks.items()}
            for name, image in case_results(case, noisy).items():
                image, region = image if isinstance(image, tuple) else (image, "real")
                q = image_quality(sharp, image, masks[region])
                row = gains.setdefault(name, {"y": [], "rgb": []})
                row["y"].append(q["psnr_y"] - base[region]["psnr_y"])
                row["rgb"].append(q["psnr"] - base[region]["psnr"])
            row = gains.setdefault("blurred input (PSNR, dB)", {"y": [], "rgb": []})
            row["y"].append(base["real"]["psnr_y"])
            row["rgb"].append(base["real"]["psnr"])
            bar.update(task, advance=1, description=scene)
    rows = [{"change": k, "per_scene_y": [round(x, 2) for x in v["y"]],
             "mean_y": round(float(np.mean(v["y"])), 2),
             "per_scene_rgb": [round(x, 2) for x in v["rgb"]],
             "mean_rgb": round(float(np.mean(v["rgb"])), 2)}
            for k, v in gains.items()]  # fmt: skip
    command = "uv run python scripts/results_edi_causes.py " + " ".join(
        "MIDDLEBURY_DIR" if prev == "--data" else arg
        for prev, arg in zip(["", *(argv or sys.argv[1:])], argv or sys.argv[1:], strict=False)
    )  # the real pairs' folder is the user's own
    result = {"scenes": scenes, "blur_px": args.blur_px, "command": command.strip(),
              "metric": "PSNR gain (dB) of EDI's middle frame over the blurred input, in "
              "luminance (Y) and in RGB, on the pixels that show the real image throughout the "
              "exposure unless a row says otherwise",
              "seconds": round(time.time() - start, 1), "rows": rows}  # fmt: skip
    args.out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out_dir / "edi_causes.json", json.dumps(result, indent=2) + "\n")
    lines = ["<!-- written by scripts/results_edi_causes.py; do not edit by hand -->", "",
             "## What limits EDI: one change at a time (real pairs)", "",
             f"{result['metric']}; scenes {', '.join(scenes)}, {args.blur_px:g} px pan during "
             f"a 200 ms exposure. Run time {result['seconds']} s (shared machine under load).",
             "", "```bash", result["command"], "```", "",
             f"| change | {' | '.join(f'{s} (Y)' for s in scenes)} | mean (Y) | mean (RGB) |",
             "|---|" + "---|" * (len(scenes) + 2)]  # fmt: skip
    for r in rows:
        fmt = "{:.2f}" if r["change"].startswith("blurred input") else "{:+.2f}"
        values = " | ".join(fmt.format(x) for x in r["per_scene_y"])
        lines.append(f"| {r['change']} | {values} | {fmt.format(r['mean_y'])} | "
                     f"{fmt.format(r['mean_rgb'])} |")  # fmt: skip
    write_text_atomic(args.out_dir / "edi_causes.md", "\n".join(lines) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
