"""The loss-landscape study (the paper's Figure 3) on synthetic test frames and on real pairs;
writes docs/results/landscape.json, docs/results/landscape.md and docs/images/landscape/.

    uv run python scripts/results_landscape.py --data DATA/stereo [--synthetic DIR]

``--data`` is a folder holding Middlebury scene folders (``middlebury2003-cones``,
``middlebury2003-teddy``, ``middlebury-tsukuba``); without it the real pairs are left out.
``--synthetic`` is a folder written by ``evstereo simulate``; without it two test sequences
are simulated into a temporary folder first (``evstereo simulate --config
configs/sim/synth-target-test.yaml --sequences 2``).

For every frame and right input (FireNet and E2VID after five earlier windows, the voxel grid,
the event count image; the right view's own gray image as a control that shares the left's
modality; i.i.d. noise as a floor that shares nothing) each loss of
``evstereo.eval.landscape`` is evaluated over shifts around the ground-truth disparity, and the
paper's claim (only SSIM on gradients has its minimum at the true alignment with a clear basin)
is checked row by row. Every number in the written files comes from this run.
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.eval.landscape import (  # noqa: E402
    CLEAR_BASIN_MAX_OFFSET_PX,
    CLEAR_BASIN_MIN_DEPTH,
    LOSSES,
    PAPER_LOSSES,
    ShiftGrid,
    claim_verdict,
    compute_landscapes,
    summarize,
)
from evstereo.eval.landscape_inputs import (  # noqa: E402
    DEFAULT_HISTORY,
    DEFAULT_RIGHT_INPUTS,
    describe_inputs,
    event_windows,
    left_tensor,
    right_inputs,
)
from evstereo.eval.landscape_plots import LOSS_LABELS, plot_curves, plot_heatmaps  # noqa: E402
from evstereo.fileio import write_text_atomic  # noqa: E402
from evstereo.progress import track  # noqa: E402

SCENES = ("middlebury2003-cones", "middlebury2003-teddy", "middlebury-tsukuba")
MOTION, PRESET = "pan", "clean"
CONTROL, FLOOR = "gray (control)", "noise (floor)"
SIM_CONFIG = "configs/sim/synth-target-test.yaml"


def simulate(out: Path) -> None:
    command = ["simulate", "--config", SIM_CONFIG, "--out", str(out), "--sequences", "2"]
    subprocess.run(
        [sys.executable, "-c", "from evstereo.cli import run; run()", *command],
        check=True,
        cwd=ROOT,
    )


def synthetic_frames(root: Path, frame: int):
    """(name, left (H, W, 3), windows, window events, window_us, right gray, D^l, D^r)."""
    from evstereo.data.synthetic import HISTORY_KEY, SyntheticStereo

    ds = SyntheticStereo(root, history_windows=DEFAULT_HISTORY, frames=[frame])
    for i in range(len(ds)):
        s = ds[i]
        windows = torch.cat([s[HISTORY_KEY], s["right_voxel"][None]])
        yield {
            "case": f"synthetic/{s['sequence']}/frame{s['frame_index']}",
            "source": "synthetic",
            "left": s["left"].permute(1, 2, 0).numpy(),
            "windows": windows,
            "window_events": s["right_events"],
            "window_us": float(ds.window_us),
            "right_gray": s["right_gray"][0].numpy(),
            "disparity_left": s["disparity_left"][0].numpy(),
            "disparity_right": s["disparity_right"][0].numpy(),
        }


def real_frames(data: Path):
    from evstereo.eval.landscape_inputs import LUMA_WEIGHTS
    from evstereo.eval.real_cases import DEFAULT_SCALES, build_case

    for scene in SCENES:
        if not (data / scene).is_dir():
            print(f"no {scene} under {data}: left out", file=sys.stderr)
            continue
        case = build_case(data / scene, MOTION, PRESET, DEFAULT_SCALES[scene][0])
        windows, last, window_us = event_windows(
            case.events, t_end_us=case.t_end_us, history=DEFAULT_HISTORY
        )
        yield {
            "case": case.name,
            "source": "middlebury",
            "left": case.left,
            "windows": windows,
            "window_events": last,
            "window_us": window_us,
            "right_gray": case.pair.right @ np.asarray(LUMA_WEIGHTS, np.float32),
            "disparity_left": case.disparity,
            "disparity_right": case.pair.disparity_right,
        }


def plane(d: np.ndarray | None) -> torch.Tensor | None:
    return None if d is None else torch.from_numpy(np.asarray(d, np.float32))[None, None]


def study(frame: dict, grid: ShiftGrid, reconstructors: dict, seed: int) -> dict:
    inputs = right_inputs(
        frame["windows"],
        frame["window_events"],
        window_us=frame["window_us"],
        names=DEFAULT_RIGHT_INPUTS,
        reconstructors=reconstructors,
    )
    H, W = frame["left"].shape[:2]
    inputs[CONTROL] = torch.from_numpy(np.ascontiguousarray(frame["right_gray"], np.float32))[
        None, None
    ]
    noise = np.random.default_rng(seed).random((H, W), dtype=np.float32)
    inputs[FLOOR] = torch.from_numpy(noise)[None, None]
    d_right = frame["disparity_right"]
    left = left_tensor(frame["left"])
    return {
        name: compute_landscapes(
            left, right, plane(frame["disparity_left"]), plane(d_right), losses=LOSSES, grid=grid
        )
        for name, right in inputs.items()
    }


def input_descriptions() -> dict[str, str]:
    described = dict(describe_inputs(DEFAULT_RIGHT_INPUTS, DEFAULT_HISTORY))
    described[CONTROL] = (
        "the right view's own gray image: the real right image for the real pairs (the left's "
        "modality), the right sensor's linear gray frame for the synthetic frames (whose left "
        "frame is gamma-encoded, so even this control differs in brightness from the left)"
    )
    described[FLOOR] = "i.i.d. uniform noise, unrelated to the scene"
    return described


def cell(summary: dict) -> str:
    mark = "✓" if summary["clear_minimum_at_zero"] else "✗"
    width = f"{summary['basin_width_px']:g}{'+' if summary['basin_open'] else ''}"
    return f"{mark} {summary['argmin_x_px']:+.2f} / {summary['depth']:.2f} / {width}"


def fragment(record: dict) -> str:
    rows = record["rows"]
    inputs = list(dict.fromkeys(r["input"] for r in rows))
    lines = [
        "## Loss landscapes (the paper's Figure 3)",
        "",
        "Written by `uv run python scripts/results_landscape.py` "
        f"(`{record['command']}`); machine-readable: [landscape.json](landscape.json). How the "
        "figures are defined (the shift, the pixels averaged, depth, basin): "
        "[docs/losses.md](../losses.md#loss-landscapes).",
        "",
        "Each frame's right view (a right input made from the right camera's events) is warped "
        "to the left image by the ground-truth disparity plus a shift `dx` (and `dy` for the "
        "heat maps), and each loss is averaged over the pixels whose ground truth is known, "
        "whose match stays inside the right image at every shift and which pass the left-right "
        "check where the right ground truth exists. "
        f"Shifts: curve `dx` in ±{record['grid']['max_x_px']:g} px by "
        f"{record['grid']['step_x_px']:g}, heat map `dy` in ±{record['grid']['max_y_px']:g} px.",
        "",
        "Cases: "
        + "; ".join(f"`{c}`" for c in dict.fromkeys(r["case"] for r in rows))
        + f". Real pairs: the real left image, right events simulated from the real right "
        f"image moving along the `{MOTION}` trajectory (`{PRESET}` preset, ending at the "
        "rectified pose), real ground truth (Middlebury, Scharstein and Szeliski).",
        "",
        "Right inputs:",
        "",
    ]
    for name, text in record["inputs"].items():
        lines.append(f"- `{name}`: {text}")
    lines += [
        "",
        "### The paper's claim, row by row",
        "",
        "Claim: *only SSIM on gradients has its minimum at the true alignment with a clear "
        "basin*. A loss is ✓ when its curve's minimum is within "
        f"{CLEAR_BASIN_MAX_OFFSET_PX:g} px of the alignment and its depth is at least "
        f"{CLEAR_BASIN_MIN_DEPTH:g}. Each cell: ✓/✗, minimum `dx` (px) / depth / basin width "
        "(px; `+`: the basin reaches the end of the shifts). Verdict: *agrees* (SSIM on "
        "gradients ✓, L1, L1 of gradients and SSIM ✗), *partly* (SSIM on gradients ✓ and "
        "another too), *disagrees* (SSIM on gradients ✗). The control (the right view's own "
        "gray image: on the real pairs every loss should find the alignment) and the floor "
        "(noise: none should) "
        "are not part of the tally.",
        "",
        "| case | input | " + " | ".join(LOSS_LABELS[k] for k in PAPER_LOSSES) + " | verdict |",
        "|---|---|" + "---|" * len(PAPER_LOSSES) + "---|",
    ]
    by = {(r["case"], r["input"], r["loss"]): r for r in rows}
    verdicts = record["verdicts"]
    for case in dict.fromkeys(r["case"] for r in rows):
        for name in inputs:
            cells = [cell(by[(case, name, loss)]) for loss in PAPER_LOSSES]
            lines.append(
                f"| {case} | {name} | " + " | ".join(cells) + f" | {verdicts[case][name]} |"
            )
    lines += ["", "Tally over the event inputs (control and floor left out):", ""]
    lines += ["| input | agrees | partly | disagrees |", "|---|---|---|---|"]
    for name in inputs:
        if name in (CONTROL, FLOOR):
            continue
        got = [verdicts[c][name] for c in verdicts]
        lines.append(
            f"| {name} | "
            + " | ".join(str(got.count(v)) for v in ("agrees", "partly", "disagrees"))
            + " |"
        )
    lines += [
        "",
        "Mean over the cases of each loss's minimum `dx` (px) and depth, per right input "
        "(a minimum that sits off 0 for every loss points at the input, not at the loss: an "
        "event image made over a moving window spreads its edges along the motion):",
        "",
        "| input | " + " | ".join(LOSS_LABELS[k] for k in LOSSES) + " |",
        "|---|" + "---|" * len(LOSSES),
    ]
    for name in inputs:
        cells = []
        for loss in LOSSES:
            picked = [r for r in rows if r["input"] == name and r["loss"] == loss]
            shift = np.mean([r["argmin_x_px"] for r in picked])
            depth = np.mean([r["depth"] for r in picked])
            cells.append(f"{shift:+.2f} / {depth:.2f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    others = [loss for loss in LOSSES if loss not in PAPER_LOSSES]
    lines += [
        "",
        "### The recipe's multi-scale gradient SSIM and the nets' kinds of cost",
        "",
        "Same cells for SSIM of gradients at the training recipe's scales (1, 2, 4), a census "
        "(5x5, soft Hamming) cost and zero-mean normalised cross-correlation (9x9), the "
        "image-level analogue of the nets' normalised feature correlation.",
        "",
        "| case | input | " + " | ".join(LOSS_LABELS[k] for k in others) + " |",
        "|---|---|" + "---|" * len(others),
    ]
    for case in dict.fromkeys(r["case"] for r in rows):
        for name in inputs:
            cells = [cell(by[(case, name, loss)]) for loss in others]
            lines.append(f"| {case} | {name} | " + " | ".join(cells) + " |")
    lines += ["", "### Figures", ""]
    for case, files in record["figures"].items():
        lines.append(f"`{case}`: curves (normalised to [0, 1] per curve, dots at the minima)")
        lines.append("")
        lines.append(f"![{case} curves](../images/landscape/{files['curves']})")
        lines.append("")
        lines.append("heat maps (normalised; a cross at the minimum)")
        lines.append("")
        lines.append(f"![{case} heat maps](../images/landscape/{files['heatmaps']})")
        lines.append("")
    lines.append(f"Run on {record['machine']}.")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, help="folder of Middlebury scene folders")
    parser.add_argument("--synthetic", type=Path, help="a folder written by evstereo simulate")
    parser.add_argument("--frame", type=int, default=8, help="frame index in each sequence")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    parser.add_argument("--images", type=Path, default=ROOT / "docs" / "images" / "landscape")
    parser.add_argument(
        "--render-only",
        action="store_true",
        help="rewrite landscape.md from the landscape.json under --out, computing nothing",
    )
    args = parser.parse_args()
    if args.render_only:
        record = json.loads((args.out / "landscape.json").read_text(encoding="utf-8"))
        record["inputs"] = input_descriptions()
        write_text_atomic(args.out / "landscape.md", fragment(record))
        print(f"wrote {args.out / 'landscape.md'} from {args.out / 'landscape.json'}")
        return
    torch.manual_seed(0)
    grid = ShiftGrid()
    with tempfile.TemporaryDirectory() as tmp:
        synthetic = args.synthetic
        if synthetic is None:
            synthetic = Path(tmp) / "synth"
            simulate(synthetic)
        frames = list(synthetic_frames(synthetic, args.frame))
        if args.data is not None:
            frames += list(real_frames(args.data))
        rows, verdicts, figures = [], {}, {}
        reconstructors: dict = {}
        args.images.mkdir(parents=True, exist_ok=True)
        for k, frame in enumerate(track(frames, "landscapes")):
            maps = study(frame, grid, reconstructors, seed=k)
            case = frame["case"]
            stem = case.replace("/", "_")
            figures[case] = {"curves": f"{stem}_curves.png", "heatmaps": f"{stem}_heatmaps.png"}
            plot_curves(maps, args.images / figures[case]["curves"], title=case)
            plot_heatmaps(maps, args.images / figures[case]["heatmaps"], title=case)
            verdicts[case] = {}
            for name, by_loss in maps.items():
                summaries = {loss: summarize(land) for loss, land in by_loss.items()}
                verdicts[case][name] = claim_verdict(summaries)
                for loss, s in summaries.items():
                    rows.append(
                        {
                            "case": case,
                            "source": frame["source"],
                            "input": name,
                            **s.to_dict(),
                            "pixels": by_loss[loss].pixels,
                            "curve": [round(float(v), 6) for v in by_loss[loss].curve],
                            "heat": [[round(float(v), 6) for v in r] for r in by_loss[loss].heat],
                        }
                    )
    described = input_descriptions()
    command = shlex.join(
        ["uv", "run", "python", "scripts/results_landscape.py"]
        + (["--data", "DATA/stereo"] if args.data is not None else [])
        + (["--synthetic", "DIR"] if args.synthetic is not None else [])
    )
    record = {
        "command": command,
        "grid": {
            "max_x_px": grid.max_x_px,
            "step_x_px": grid.step_x_px,
            "max_y_px": grid.max_y_px,
            "step_y_px": grid.step_y_px,
            "heat_step_x_px": grid.heat_step_x_px,
        },
        "clear_basin": {
            "max_offset_px": CLEAR_BASIN_MAX_OFFSET_PX,
            "min_depth": CLEAR_BASIN_MIN_DEPTH,
        },
        "inputs": described,
        "verdicts": verdicts,
        "figures": figures,
        "rows": rows,
        "machine": f"{platform.machine()}, {torch.get_num_threads()} torch threads",
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / "landscape.json", json.dumps(record, indent=1) + "\n")
    write_text_atomic(args.out / "landscape.md", fragment(record))
    print(f"wrote {args.out / 'landscape.md'}, {args.out / 'landscape.json'}, {len(frames)} cases")


if __name__ == "__main__":
    main()
