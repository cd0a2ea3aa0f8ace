"""What limits EDI with aligned events: one change at a time, on the real-pair blur cases.

Each case (:mod:`evstereo.eval.real_blur`: the real left image blurred along a pan, the right
events of the real right image along the same pan) is deblurred with the events aligned by the
ground truth (pulled, the pixels the right camera sees) and then with one thing changed:

* ``ideal``: events simulated from the *left* image itself along the same path (no alignment at
  all): what EDI can reach with this sensor model, the bound on any alignment;
* contrast: ``c`` fixed at the simulator's threshold, searched in the default range, searched in a
  narrower range;
* ``log offset b``: EDI in ``log(I + b)`` instead of ``log I`` (the sensor's linear segment
  below its knee behaves like an offset);
* ``noisy sensor``: the right events from the ``noisy`` preset (leak, shot noise, hot-pixel-like
  rates), with and without the correction bound;
* ``time-resolved alignment``: each eighth of the exposure aligned by the disparity of its own
  time (the content moves during the exposure);
* ``no occlusion test``: every left pixel takes its partner's events.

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
BOUND = 0.6


def psnr(sharp, image) -> float:
    from skimage.metrics import peak_signal_noise_ratio

    return float(peak_signal_noise_ratio(sharp, image, data_range=1.0))


def offset_deblur(blurred, events, t_s, t_e, c, b):
    """EDI in ``log(I + b)``: ``L(f) = (B + b) / mean(exp(c E)) - b`` (linear intensity)."""
    from evstereo.apps.edi import encode, linearize, prepare_exposure

    denom = prepare_exposure(events, t_s, t_e).mean_exp(c)[..., None]
    return encode((linearize(blurred) + b) / denom - b)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, required=True, help="folder of Middlebury scenes")
    parser.add_argument("--blur-px", type=float, default=16.0)
    parser.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)

    from evstereo.apps import deblur, gather_events_to_left, visible_in_right
    from evstereo.eval.real_blur import build_blur_case
    from evstereo.events import Events
    from evstereo.fileio import write_text_atomic
    from evstereo.progress import make_progress
    from evstereo.sim.moving_image import events_of_moving_image

    start = time.time()
    gains: dict[str, list[float]] = {}
    scenes = [s for s in SCALES if (args.data / s).is_dir()]
    with make_progress() as bar:
        task = bar.add_task("causes", total=len(scenes))
        for scene in scenes:
            case = build_blur_case(args.data / scene, SCALES[scene], blur_px=args.blur_px)
            noisy = build_blur_case(
                args.data / scene, SCALES[scene], blur_px=args.blur_px, preset="noisy"
            )
            f, t_s, t_e = case.t_ref_us, case.t_start_us, case.t_end_us
            sharp, dl, dr = case.sharp_at(f), case.disparity_at(f), case.disparity_at(f, "right")
            base = psnr(sharp, case.blurred)

            def aligned(events, d_left=dl, d_right=dr):
                return gather_events_to_left(
                    events, d_left, visible=visible_in_right(d_left, d_right)
                )

            def edi(events, c=THRESHOLD, case=case, **kw):
                return deblur(
                    case.blurred, events, case.t_start_us, case.t_end_us, c=c,
                    span_us=(0, case.t_end_us), **kw,
                )[0][0]  # fmt: skip

            truth = aligned(case.events)
            edges = np.linspace(t_s, t_e, 9).astype(np.int64)
            sliced = Events.concatenate([
                aligned(case.events.window(a, b), case.disparity_at((a + b) // 2),
                        case.disparity_at((a + b) // 2, "right"))
                for a, b in zip(edges[:-1], edges[1:], strict=True)
            ])  # fmt: skip
            ideal = events_of_moving_image(case.pair.left, case.path, seed=1)
            results = {
                "true alignment, c = 0.2 (reference)": edi(truth),
                "true alignment, c = 0.2, correction bounded to 0.6": edi(
                    truth, max_log_correction=BOUND
                ),
                "ideal: the left image's own events, c = 0.2": edi(ideal),
                "true alignment, c searched in [0.05, 0.8] (default)": edi(truth, c=None),
                "true alignment, c searched in [0.1, 0.5]": edi(truth, c=None, c_range=(0.1, 0.5)),
                "true alignment, log offset b = 0.01": offset_deblur(
                    case.blurred, truth, t_s, t_e, THRESHOLD, 0.01
                ),
                "true alignment, log offset b = 0.03": offset_deblur(
                    case.blurred, truth, t_s, t_e, THRESHOLD, 0.03
                ),
                "noisy sensor, true alignment": edi(aligned(noisy.events)),
                "noisy sensor, true alignment, correction bounded to 0.6": edi(
                    aligned(noisy.events), max_log_correction=BOUND
                ),
                "time-resolved true alignment (8 slices)": edi(sliced),
                "true alignment without the occlusion test": edi(
                    gather_events_to_left(case.events, dl)
                ),
            }
            for name, image in results.items():
                gains.setdefault(name, []).append(psnr(sharp, image) - base)
            gains.setdefault("blurred input (PSNR, dB)", []).append(base)
            bar.update(task, advance=1, description=scene)
    rows = [{"change": k, "per_scene": [round(x, 2) for x in v], "mean": round(float(np.mean(v)), 2)}
            for k, v in gains.items()]  # fmt: skip
    command = "uv run python scripts/results_edi_causes.py " + " ".join(
        "MIDDLEBURY_DIR" if prev == "--data" else arg
        for prev, arg in zip(["", *(argv or sys.argv[1:])], argv or sys.argv[1:], strict=False)
    )  # the real pairs' folder is the user's own
    result = {"scenes": scenes, "blur_px": args.blur_px, "command": command.strip(),
              "metric": "PSNR gain (dB) of EDI's middle frame over the blurred input",
              "seconds": round(time.time() - start, 1), "rows": rows}  # fmt: skip
    args.out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out_dir / "edi_causes.json", json.dumps(result, indent=2) + "\n")
    lines = ["<!-- written by scripts/results_edi_causes.py; do not edit by hand -->", "",
             "## What limits EDI: one change at a time (real pairs)", "",
             f"{result['metric']}, scenes {', '.join(scenes)}, {args.blur_px:g} px pan during "
             f"a 200 ms exposure. Run time {result['seconds']} s (shared machine under load).",
             "", "```bash", result["command"], "```", "",
             f"| change | {' | '.join(scenes)} | mean |", "|---|" + "---|" * (len(scenes) + 1)]  # fmt: skip
    for r in rows:
        fmt = "{:.2f}" if r["change"].startswith("blurred input") else "{:+.2f}"
        values = " | ".join(fmt.format(x) for x in r["per_scene"])
        lines.append(f"| {r['change']} | {values} | {fmt.format(r['mean'])} |")
    write_text_atomic(args.out_dir / "edi_causes.md", "\n".join(lines) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
