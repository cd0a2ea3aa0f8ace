"""Choose the parameters of :func:`evstereo.apps.refine_right_disparity` on a validation set.

Generates the blur-heavy validation data (``configs/sim/synth-blur-val.yaml``, the validation
page of ``scripts/results_alignment.py``) with another seed (901; that page uses the config's
310, the test page ``synth-blur-test`` its 300), predicts
``D^r`` once per covered frame with ``--model``, then scores EDI (searched c) with events
aligned by the refined disparity for every ``window_px`` x ``prior_weight`` of the grid, as the
share of the PSNR gap from unaligned to ground-truth-aligned events that it recovers. Writes
``docs/results/alignment_tuning.md`` and ``.json``; the library's defaults are the cell with the
largest prior weight within one point of the best (where the data cannot tell them apart, the
network keeps its say).

    uv run python scripts/tune_alignment_refinement.py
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

WINDOWS = (11, 15, 21, 27, 35, 45)
PRIOR_WEIGHTS = (0.0, 0.005, 0.01, 0.02)
TOLERANCE = 1.0  # percentage points of gap
VAL_CONFIG = ROOT / "configs" / "sim" / "synth-blur-val.yaml"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sequences", type=int, default=8)
    parser.add_argument("--seed", type=int, default=901)
    parser.add_argument("--model", default="default")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)

    from tqdm import tqdm

    from evstereo.apps import (
        align_events,
        consistent_right_disparity,
        deblur,
        refine_right_disparity,
    )
    from evstereo.config import load_config
    from evstereo.sim.dataset import SimConfig, generate_dataset

    start = time.time()
    config = dataclasses.replace(load_config(SimConfig, VAL_CONFIG), **bench.OVERRIDES)
    psnr: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        generate_dataset(config, data, sequences=args.sequences, seed=args.seed)
        frames = []
        for fr in bench.covered_frames(data):
            d_pred, d_left, _ = bench.predicted_disparity(
                f"model:{args.model}", fr.blurred, None, fr.events, fr.t_us
            )
            frames.append((fr.events, fr.blurred, fr.sharp, fr.d_true, d_pred, d_left,
                           fr.t_start, fr.t_end, fr.span))  # fmt: skip
        cells = [(w, lam) for w in WINDOWS for lam in PRIOR_WEIGHTS]
        for events, blurred, sharp, d_true, d_pred, _, t_s, t_e, span in tqdm(frames, "frames"):
            exposure = events.window(t_s, t_e)
            maps = {"unaligned": None, "ground_truth": d_true, "predicted": d_pred}
            for w, lam in cells:
                maps[f"{w}/{lam:g}"] = refine_right_disparity(
                    d_pred, exposure, blurred, window_px=w, prior_weight=lam
                )
            for name, d in maps.items():
                ev = events if d is None else align_events(events, d)
                out, _ = deblur(blurred, ev, t_s, t_e, span_us=span)
                psnr.setdefault(name, []).append(bench.metrics(sharp, out[0])[0])
    mean = {k: float(np.mean(v)) for k, v in psnr.items()}
    a, c = mean["unaligned"], mean["ground_truth"]
    gap = {k: 100 * (v - a) / (c - a) for k, v in mean.items()}
    top = max(gap[f"{w}/{lam:g}"] for w, lam in cells)
    # the strongest pull towards the network among the cells within TOLERANCE of the top: where
    # the data cannot tell them apart, keep the prediction's say
    best = max(
        ((w, lam) for w, lam in cells if gap[f"{w}/{lam:g}"] >= top - TOLERANCE),
        key=lambda cell: (cell[1], gap[f"{cell[0]}/{cell[1]:g}"]),
    )
    # the chosen cell with the left-right check, for both ways of setting c
    check = bench.LR_CHECK_PX
    for events, blurred, sharp, d_true, d_pred, d_left, t_s, t_e, span in frames:
        refined = refine_right_disparity(
            d_pred, events.window(t_s, t_e), blurred, window_px=best[0], prior_weight=best[1]
        )
        maps = {
            "unaligned": None,
            "ground_truth": d_true,
            "predicted": d_pred,
            "refined": refined,
            "lr_checked": consistent_right_disparity(d_pred, d_left, threshold_px=check),
            "refined_lr_checked": consistent_right_disparity(refined, d_left, threshold_px=check),
        }
        for name, d in maps.items():
            ev = events if d is None else align_events(events, d)
            for mode, c in (("searched", None), ("threshold", bench.THRESHOLD)):
                out, _ = deblur(blurred, ev, t_s, t_e, c=c, span_us=span)
                psnr.setdefault(f"{mode}:{name}", []).append(bench.metrics(sharp, out[0])[0])
    checked_gap = {}
    for mode in ("searched", "threshold"):
        lo, hi = np.mean(psnr[f"{mode}:unaligned"]), np.mean(psnr[f"{mode}:ground_truth"])
        for name in ("predicted", "refined", "lr_checked", "refined_lr_checked"):
            value = np.mean(psnr[f"{mode}:{name}"])
            checked_gap[f"{mode}:{name}"] = round(float(100 * (value - lo) / (hi - lo)), 1)
    result = {
        "command": "uv run python scripts/tune_alignment_refinement.py "
        + " ".join(argv or sys.argv[1:]),
        "dataset": f"{config.name} with the alignment overrides, {args.sequences} sequences, "
        f"seed {args.seed}, {len(frames)} frames",
        "model": args.model,
        "psnr": {k: round(v, 3) for k, v in mean.items()},
        "gap_recovered_percent": {k: round(v, 1) for k, v in gap.items()},
        "best": {"window_px": best[0], "prior_weight": best[1]},
        "chosen_cell_gap_percent": checked_gap,
        "seconds": round(time.time() - start, 1),
    }
    lines = [
        "<!-- written by scripts/tune_alignment_refinement.py; do not edit by hand -->",
        "",
        "## Alignment refinement: its parameters, chosen on a validation set",
        "",
        f"Validation data: {result['dataset']} (not the benchmark's sequences). Share of the "
        "EDI PSNR gap from unaligned to ground-truth-aligned events (c searched) recovered with "
        f"events aligned by `refine_right_disparity` on model `{args.model}`'s D^r, per "
        f"window and prior weight; the unrefined prediction recovers {gap['predicted']:.1f} %.",
        "",
        "```bash",
        result["command"].strip(),
        "```",
        "",
        "| window_px | " + " | ".join(f"prior_weight {lam:g}" for lam in PRIOR_WEIGHTS) + " |",
        "|---|" + "---|" * len(PRIOR_WEIGHTS),
    ]
    for w in WINDOWS:
        cells_text = " | ".join(f"{gap[f'{w}/{lam:g}']:.1f} %" for lam in PRIOR_WEIGHTS)
        lines.append(f"| {w} | {cells_text} |")
    lines += [
        "",
        f"Chosen (the library's defaults): window_px {best[0]}, prior_weight {best[1]:g}, the "
        f"largest prior weight within {TOLERANCE:g} point of the best cell ({top:.1f} %).",
        "",
        f"The chosen cell with the {check:g} px left-right check (the rows of "
        "`results_alignment.py`), per way of setting c:",
        "",
        "| c | predicted | refined | left-right-checked | refined, then checked |",
        "|---|---|---|---|---|",
    ]
    for mode in ("searched", "threshold"):
        cells_text = " | ".join(
            f"{checked_gap[f'{mode}:{name}']:.1f} %"
            for name in ("predicted", "refined", "lr_checked", "refined_lr_checked")
        )
        lines.append(f"| {mode} | {cells_text} |")
    lines.append("")
    from evstereo.fileio import write_result_files

    write_result_files(args.out_dir, "alignment_tuning", result, "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
