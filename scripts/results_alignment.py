"""EDI deblurring with unaligned, predicted and ground-truth-aligned events on synthetic data.

Generates a small test set with ``evstereo.sim`` (the ``synth-target-test`` config with a longer
exposure, so that the left frames are visibly blurred), deblurs each covered left frame with EDI
(:func:`evstereo.apps.deblur`) using the right events (a) as they are, (b) aligned by a
"predicted" disparity (``--disparity-source``; also refined on the events,
:func:`evstereo.apps.refine_right_disparity`, and left-right-checked when the source gives
``D^l``), (c) aligned by the ground-truth ``D^r``, and
scores PSNR / SSIM against the sharp left frame at the exposure's middle. Writes
``docs/results/alignment.json`` and ``docs/results/alignment.md``; ``--images`` also writes the
pictures of ``docs/applications.md``.

    uv run python scripts/results_alignment.py --disparity-source sgbm --images docs/images/apps
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "sim" / "synth-target-test.yaml"
OVERRIDES = {"fps": 5.0, "exposure_ms": 150.0, "lead_ms": 100.0, "frames": 3, "preview": False}
THRESHOLD = 0.2  # the simulator's nominal contrast threshold (event preset "clean")
LR_CHECK_PX = 1.0  # the left-right check of row (b'): |D^r - D^l(x + D^r)| < 1 px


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


def predicted_disparity(source, left, right_gray, events, t_us, window_ms=50.0):
    """``(D^r, D^l or None, label)`` of the ``--disparity-source``."""
    from evstereo.apps.edi import to_gray

    if source == "sgbm":
        gray_left = to_gray(left)
        gray_right = np.power(np.clip(right_gray / 0.8, 0, 1), 1 / 2.2)  # to the left's response
        return (
            sgbm_right_disparity(gray_left, gray_right),
            None,
            (
                "OpenCV StereoSGBM, blurred left gray vs the right sensor's gray frame (simulator "
                "ground truth; a real event camera gives no such frame), right view as reference"
            ),
        )
    if source.startswith("model:"):
        from evstereo.pipeline import StereoPipeline

        name = source.removeprefix("model:")
        pipe = StereoPipeline.load(name)
        window = events.window(t_us - round(window_ms * 1e3), t_us)
        d_left, d_right = pipe.predict(left, window, t_end_us=t_us, window_ms=window_ms)
        return d_right, d_left, f"stereo model {name} ({pipe.describe()})"
    if source == "ground_truth":
        raise ValueError("ground_truth is row (c) already; pick sgbm or model:<name>")
    raise ValueError(f"--disparity-source must be sgbm or model:<name>, got {source!r}")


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
    t_end: int  # exposure end, us
    span: tuple[int, int]  # the span the events were recorded over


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
            last_t = int(f["right/subframe_t_us"][-1])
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
                    span=(0, last_t),
                )


def metrics(sharp, image):
    from skimage.metrics import peak_signal_noise_ratio, structural_similarity

    return (
        float(peak_signal_noise_ratio(sharp, image, data_range=1.0)),
        float(structural_similarity(sharp, image, channel_axis=-1, data_range=1.0)),
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sequences", type=int, default=8)
    parser.add_argument("--seed", type=int, default=None, help="default: the config's")
    parser.add_argument("--disparity-source", default="sgbm", help="sgbm or model:<name>")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "results")
    parser.add_argument("--images", type=Path, default=None, help="write docs pictures here")
    parser.add_argument("--data", type=Path, default=None, help="keep the generated data here")
    parser.add_argument(
        "--from-data",
        type=Path,
        default=None,
        help="use a folder already written by `evstereo simulate` instead of generating one",
    )
    args = parser.parse_args(argv)

    from evstereo.apps import (
        align_events,
        consistent_right_disparity,
        deblur,
        refine_right_disparity,
    )
    from evstereo.config import load_config
    from evstereo.sim.dataset import SimConfig, generate_dataset

    config = dataclasses.replace(load_config(SimConfig, CONFIG), **OVERRIDES)
    start = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        if args.from_data is not None:
            data = args.from_data
            index = json.loads((data / "index.json").read_text())
            config = SimConfig(**index["config"]) if "config" in index else config
            args.sequences = len(index["sequences"])
            args.seed = index.get("seed", args.seed)
        else:
            data = args.data or Path(tmp) / "data"
            generate_dataset(config, data, sequences=args.sequences, seed=args.seed)
        gen_seconds = time.time() - start
        scores: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
        disparity_errors: list[np.ndarray] = []
        kept_fraction: list[float] = []
        label = None
        example = None
        for fr in covered_frames(data):
            events, blurred, d_true = fr.events, fr.blurred, fr.d_true
            d_pred, d_pred_left, label = predicted_disparity(
                args.disparity_source, blurred, fr.right_gray, events, fr.t_us
            )
            valid = np.isfinite(d_true)
            disparity_errors.append(np.abs(d_pred[valid] - d_true[valid]))
            variants = {
                "unaligned": events,
                "predicted": align_events(events, d_pred),
                "ground_truth": align_events(events, d_true),
            }
            exposure = events.window(fr.t_start, fr.t_end)
            refined = refine_right_disparity(d_pred, exposure, blurred)
            variants["predicted_refined"] = align_events(events, refined)
            if d_pred_left is not None:
                checked = consistent_right_disparity(d_pred, d_pred_left, threshold_px=LR_CHECK_PX)
                variants["predicted_lr_checked"] = align_events(events, checked)
                kept_fraction.append(float(np.isfinite(checked).mean()))
                variants["predicted_refined_lr_checked"] = align_events(
                    events,
                    consistent_right_disparity(refined, d_pred_left, threshold_px=LR_CHECK_PX),
                )
            psnr, ssim = metrics(fr.sharp, blurred)
            scores.setdefault(("blurred_input", "-"), []).append((psnr, ssim, np.nan))
            for name, ev in variants.items():
                for mode, c in (("searched", None), ("threshold", THRESHOLD)):
                    out, c_used = deblur(blurred, ev, fr.t_start, fr.t_end, c=c, span_us=fr.span)
                    psnr, ssim = metrics(fr.sharp, out[0])
                    scores.setdefault((name, mode), []).append((psnr, ssim, c_used))
            if example is None:
                example = (fr.sharp, blurred, variants, fr.t_start, fr.t_end, fr.span)
        seconds = time.time() - start
    rows = []
    for (name, mode), values in scores.items():
        v = np.array(values, dtype=np.float64)
        row = {
            "events": name,
            "c_mode": mode,
            "psnr": round(float(v[:, 0].mean()), 3),
            "ssim": round(float(v[:, 1].mean()), 4),
            "c_mean": None if mode == "-" else round(float(np.nanmean(v[:, 2])), 4),
            "frames": len(values),
        }
        if name == "predicted":
            row["source"] = f"{args.disparity_source}: {label}"
        elif name == "predicted_refined":
            row["source"] = (
                f"{args.disparity_source}, refined by matching the exposure's events to the "
                "blurred frame's edges (evstereo.apps.refine_right_disparity)"
            )
        elif name == "predicted_refined_lr_checked":
            row["source"] = (
                f"{args.disparity_source}, refined, then events kept where the refined D^r passes "
                f"the {LR_CHECK_PX:g} px left-right check"
            )
        elif name == "predicted_lr_checked":
            row["source"] = (
                f"{args.disparity_source}, events kept where |D^r - D^l(x + D^r)| < "
                f"{LR_CHECK_PX:g} px ({100 * np.mean(kept_fraction):.0f} % of the pixels)"
            )
        elif name == "ground_truth":
            row["source"] = "simulator D^r"
        rows.append(row)
    command = "uv run python scripts/results_alignment.py " + " ".join(argv or sys.argv[1:])
    result = {
        "dataset": f"{config.name} (fps {config.fps}, exposure {config.exposure_ms} ms, lead "
        f"{config.lead_ms} ms, {config.frames} frames), {args.sequences} sequences, seed "
        f"{args.seed if args.seed is not None else config.seed}",
        "metric": "mean over frames of PSNR (dB) / SSIM of EDI's frame at the exposure middle "
        "against the sharp left frame",
        "command": command.strip(),
        "seconds": round(seconds, 1),
        "generation_seconds": round(gen_seconds, 1),
        "rows": rows,
        "predicted_disparity": disparity_accuracy(disparity_errors),
    }
    write_results(args.out_dir, result)
    if args.images is not None and example is not None:
        write_images(args.images, example)
    print(json.dumps(result, indent=2))
    return 0


def disparity_accuracy(errors: list[np.ndarray]) -> dict:
    """EPE and >1 / >3 px rates (over all valid pixels of all frames) of the predicted D^r."""
    e = np.concatenate(errors) if errors else np.zeros(0)
    if e.size == 0:
        return {}
    return {
        "epe": round(float(e.mean()), 3),
        "bad1": round(float((e > 1).mean()), 4),
        "bad3": round(float((e > 3).mean()), 4),
        "n_valid": int(e.size),
    }


def write_results(out_dir: Path, result: dict) -> None:
    from evstereo.fileio import write_text_atomic

    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "alignment.json", json.dumps(result, indent=2) + "\n")
    lines = [
        "<!-- written by scripts/results_alignment.py; do not edit by hand -->",
        "",
        "## Alignment: EDI with unaligned, predicted and ground-truth-aligned events",
        "",
        f"Data: {result['dataset']}. {result['metric']}. Run time {result['seconds']} s "
        f"(data generation {result['generation_seconds']} s), measured on the shared 2-core "
        "machine under load.",
        "",
        "```bash",
        result["command"],
        "```",
        "",
        "| events | c | PSNR (dB) | SSIM | mean c | frames | source |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        c_mean = "-" if r["c_mean"] is None else f"{r['c_mean']:.3f}"
        lines.append(
            f"| {r['events']} | {r['c_mode']} | {r['psnr']:.2f} | {r['ssim']:.4f} | {c_mean} | "
            f"{r['frames']} | {r.get('source', '')} |"
        )
    lines.append("")
    acc = result.get("predicted_disparity") or {}
    if acc:
        lines += [
            f"The predicted D^r on these frames (blurred left input) against the simulator's: "
            f"EPE {acc['epe']:.2f} px, >1 px {100 * acc['bad1']:.1f} %, >3 px "
            f"{100 * acc['bad3']:.1f} % over {acc['n_valid']} valid pixels.",
            "",
        ]
    for mode in ("searched", "threshold"):
        by = {r["events"]: r["psnr"] for r in result["rows"] if r["c_mode"] == mode}
        a, c = by.get("unaligned"), by.get("ground_truth")
        for name, what in (("predicted", "the predicted disparity"),
                           ("predicted_refined", "the prediction refined on the events"),
                           ("predicted_lr_checked", "the left-right-checked prediction"),
                           ("predicted_refined_lr_checked",
                            "the refined, then left-right-checked prediction")):  # fmt: skip
            b = by.get(name)
            if None not in (a, b, c) and c != a:
                lines.append(
                    f"Gap recovered by {what} (c {mode}), (b - a) / (c - a) in PSNR: "
                    f"{100 * (b - a) / (c - a):.1f} %."
                )
    lines.append(
        "\n`threshold` uses the simulator's nominal contrast threshold c = 0.2; `searched` "
        "searches c per frame (energy `tv+edge`)."
    )
    write_text_atomic(out_dir / "alignment.md", "\n".join(lines) + "\n")


def write_images(folder: Path, example) -> None:
    """Pictures for docs/applications.md (each a few tens of KB)."""
    from evstereo.apps import deblur
    from evstereo.viz import render_events, save_png

    sharp, blurred, variants, t_s, t_e, span = example
    folder.mkdir(parents=True, exist_ok=True)
    window = {k: v.window(t_s + (t_e - t_s) // 2 - 10_000, t_s + (t_e - t_s) // 2 + 10_000)
              for k, v in variants.items()}  # fmt: skip
    gap = np.full((sharp.shape[0], 4, 3), 1.0)
    overlay = [render_events(window[k], background=sharp) / 255.0
               for k in ("unaligned", "ground_truth")]  # fmt: skip
    save_png(folder / "alignment.png", np.concatenate([overlay[0], gap, overlay[1]], axis=1))
    tiles = [blurred]
    for name in ("unaligned", "predicted", "ground_truth"):
        tiles.append(deblur(blurred, variants[name], t_s, t_e, span_us=span)[0][0])
    tiles.append(sharp)
    row = []
    for tile in tiles:
        row += [tile, gap]
    save_png(folder / "edi.png", np.concatenate(row[:-1], axis=1))
    frames, _ = deblur(blurred, variants["ground_truth"], t_s, t_e, num_frames=5, span_us=span)
    row = []
    for frame in frames:
        row += [frame, gap]
    save_png(folder / "edi_frames.png", np.concatenate(row[:-1], axis=1))


if __name__ == "__main__":
    sys.exit(main())
