"""Choose how far alignment spreads the foreground's disparity (``fatten_px``) on a validation set.

During a long exposure a foreground edge sweeps over the background pixels next to it: those
left pixels record the foreground edge's events, which the right camera sees at the
foreground's disparity, not at the background's that ``D^l`` holds at the frame's time. Giving
each pixel the largest disparity within ``k`` px on its row (:func:`evstereo.apps.fatten_foreground`)
before the events are pulled to the left grid moves those events with the foreground.

Generates the blur-heavy validation data (``configs/sim/synth-blur-val.yaml`` with seed 901, as
``scripts/tune_alignment_refinement.py``; the validation page of ``results_alignment.py`` uses
the config's 310, the test page ``synth-blur-test`` its 300), predicts ``D^l`` and ``D^r`` once
per covered frame with each ``--models`` model, and scores EDI (the threshold and the sensor's
lin-log response, the ``sensor`` mode of ``results_alignment.py``) with events pulled by the
true and by each model's disparity fattened by every ``k`` of the grid. Writes
``docs/results/alignment_fatten.{md,json}``.

The rule, fixed before the first run: ``DEFAULT_FATTEN_PX`` is the ``k`` with the largest mean
PSNR of the predicted rows (the mean over ``--models``); a ``k`` within 0.05 dB of it and
smaller wins (where the data cannot tell them apart, the map is changed less).

    uv run python scripts/tune_alignment_fatten.py [--models default,voxel]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import results_alignment as bench  # noqa: E402

FATTEN_GRID = (0, 1, 2, 3, 4, 6, 8)
TIE_DB = 0.05
VAL_CONFIG = ROOT / "configs" / "sim" / "synth-blur-val.yaml"


def choose(mean_pred: dict[int, float]) -> int:
    top = max(mean_pred.values())
    return min(k for k, v in mean_pred.items() if v >= top - TIE_DB)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sequences", type=int, default=8)
    parser.add_argument("--seed", type=int, default=901)
    parser.add_argument("--models", default="default,voxel")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)

    from tqdm import tqdm

    from evstereo.apps import deblur, gather_events_to_left_fattened
    from evstereo.apps.edi_response import LinLogResponse
    from evstereo.config import load_config
    from evstereo.sim.dataset import SimConfig, generate_dataset

    start = time.time()
    models = [m.strip() for m in args.models.split(",")]
    config = dataclasses.replace(load_config(SimConfig, VAL_CONFIG), **bench.OVERRIDES)
    sensor = LinLogResponse(gain=config.right_gain / config.left_gain)
    psnr: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        generate_dataset(config, data, sequences=args.sequences, seed=args.seed)
        frames = list(bench.covered_frames(data))
        for fr in tqdm(frames, "frames"):
            maps = {"ground_truth": (fr.d_true_left, fr.d_true)}
            for model in models:
                d_right, d_left, _ = bench.predicted_disparity(
                    f"model:{model}", fr.blurred, None, fr.events, fr.t_us
                )
                maps[model] = (d_left, d_right)

            def edi(ev, weights=None, fr=fr):
                out, _ = deblur(fr.blurred, ev, fr.t_start, fr.t_end, c=bench.THRESHOLD,
                                span_us=fr.span, weights=weights, response=sensor)  # fmt: skip
                return bench.metrics(fr.sharp, out[0])[0]

            psnr.setdefault("blurred_input", []).append(bench.metrics(fr.sharp, fr.blurred)[0])
            for name, (d_left, d_right) in maps.items():
                for k in FATTEN_GRID:
                    ev, weights = gather_events_to_left_fattened(
                        fr.events, d_left, d_right, radius_px=k
                    )
                    psnr.setdefault(f"{name}/{k}", []).append(edi(ev, weights))
    mean = {key: float(np.mean(v)) for key, v in psnr.items()}
    blurred = mean["blurred_input"]
    mean_pred = {k: float(np.mean([mean[f"{m}/{k}"] for m in models])) for k in FATTEN_GRID}
    best = choose(mean_pred)
    result = {
        "command": "uv run python scripts/tune_alignment_fatten.py "
        + " ".join(argv or sys.argv[1:]),
        "dataset": f"{config.name}, {args.sequences} sequences, seed {args.seed}, "
        f"{len(frames)} frames",
        "models": models,
        "psnr": {key: round(v, 3) for key, v in mean.items()},
        "best_fatten_px": best,
        "seconds": round(time.time() - start, 1),
    }
    lines = [
        "<!-- written by scripts/tune_alignment_fatten.py; do not edit by hand -->",
        "",
        "## Alignment: how far the foreground's disparity spreads, chosen on a validation set",
        "",
        f"Validation data: {result['dataset']} (not the benchmark's sequences). Mean PSNR (dB) "
        "of EDI's frame (the threshold and the sensor's lin-log response) against the sharp "
        "frame, with events pulled to the left grid by `D^l` fattened by `k` px "
        "(`evstereo.apps.fatten_foreground`: each pixel the largest disparity within `k` px "
        f"on its row); the blurred input is {blurred:.2f} dB. Run time {result['seconds']:.0f} s.",
        "",
        "```bash",
        result["command"].strip(),
        "```",
        "",
        "| disparity | " + " | ".join(f"k = {k}" for k in FATTEN_GRID) + " |",
        "|---|" + "---|" * len(FATTEN_GRID),
    ]
    for name in ["ground_truth", *models]:
        label = "true" if name == "ground_truth" else f"model `{name}`"
        cells = " | ".join(
            f"{mean[f'{name}/{k}']:.2f} ({mean[f'{name}/{k}'] - blurred:+.2f})" for k in FATTEN_GRID
        )
        lines.append(f"| {label} | {cells} |")
    lines += [
        "",
        f"Chosen (`DEFAULT_FATTEN_PX`): k = {best}, the largest mean PSNR of the predicted rows "
        f"({mean_pred[best]:.2f} dB over the models), or the smallest k within {TIE_DB:g} dB "
        "of the largest.",
        "",
    ]
    from evstereo.fileio import write_result_files

    write_result_files(args.out_dir, "alignment_fatten", result, "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
