"""A zero-shot path measured: the intensity-intensity net matching cross-modal images.

In the spirit of ZEST (Lou et al., NeurIPS 2024): bring both views to one representation and
match them with the net trained on intensity pairs only (the shipped ``pretrain-gray``), with
no training on events. Representations (left | right):

- ``gray | recon``: the left luminance against the right FireNet reconstruction (the shipped
  ``default``'s front end, after its history windows);
- ``gray | recon matched``: the same, the reconstruction's mean and spread set to the left's;
- ``log-gradient | count``: the left log-gradient magnitude (3x3 Sobel of ``log(0.02 + I)``)
  against the right event-count image (the voxel grid's absolute sum), each divided by its
  99th percentile;
- ``log-gradient | count, blurred``: both blurred by a Gaussian of 1 px first;
- ``log-gradient | log-gradient of recon``: both sides' log-gradient magnitude.

Rows beside them: ``default`` on its own inputs and a constant at each frame's mean true
disparity (the floor). Validation splits only (``synth-target-val`` and the 64 natural
validation pairs of ``results_transfer.py``): the path is adopted only if it beats ``default``
on both, and the test split and the real pairs are then read; they are not read otherwise.
Writes ``docs/results/zero_shot.{md,json}``.

    uv run python scripts/results_zero_shot.py [--data-root data]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "scripts"))

REPRESENTATIONS = (
    "gray | recon",
    "gray | recon matched",
    "log-gradient | count",
    "log-gradient | count, blurred",
    "log-gradient | log-gradient of recon",
)


def unit(image: np.ndarray, q: float = 99.0) -> np.ndarray:
    """``image / percentile(image, q)``, clipped to [0, 1], float32."""
    return np.clip(image / (np.percentile(image, q) + 1e-6), 0.0, 1.0).astype(np.float32)


def log_gradient(gray: np.ndarray) -> np.ndarray:
    """``|∇ log(0.02 + gray)|`` (3x3 Sobel), float32."""
    import cv2

    log = np.log(gray.astype(np.float32) + 0.02)
    gx = cv2.Sobel(log, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(log, cv2.CV_32F, 0, 1, ksize=3)
    return np.sqrt(gx * gx + gy * gy)


def representations(gray: np.ndarray, recon: np.ndarray, count: np.ndarray) -> dict:
    """``name -> (left, right)`` ``(H, W)`` float32 images in [0, 1]."""
    import cv2

    def blur(image):
        return cv2.GaussianBlur(image, (0, 0), 1.0)

    matched = (recon - recon.mean()) / (recon.std() + 1e-6) * gray.std() + gray.mean()
    grad = log_gradient(gray)
    return {
        "gray | recon": (gray, recon),
        "gray | recon matched": (gray, np.clip(matched, 0, 1).astype(np.float32)),
        "log-gradient | count": (unit(grad), unit(count)),
        "log-gradient | count, blurred": (unit(blur(grad)), unit(blur(count))),
        "log-gradient | log-gradient of recon": (unit(grad), unit(log_gradient(recon))),
    }


def run_split(samples, gray_net, event_model) -> dict:
    """EPE and bad3 of every row over one split."""
    import torch

    from evstereo.data.synthetic import HISTORY_KEY
    from evstereo.eval.metrics import MetricsAccumulator

    rows = ("default", "constant", *REPRESENTATIONS)
    acc = {row: MetricsAccumulator(max_disp_px=float(event_model.max_disp_px)) for row in rows}
    weights = torch.tensor([0.299, 0.587, 0.114])[:, None, None]
    for i in range(len(samples)):
        sample = samples[i]
        gt = sample["disparity_left"][0].numpy()
        left = sample["left"]
        gray = (left * weights).sum(0).numpy().astype(np.float32)
        voxel, history = sample["right_voxel"][None], sample[HISTORY_KEY][None]
        with torch.no_grad():
            recon_t = event_model.right_from_voxel(voxel, history=history)
            one_channel = event_model.inputs.left_channels == 1
            own_left = torch.from_numpy(gray)[None, None] if one_channel else left[None]
            d = event_model.left_disparity(own_left, recon_t)[0, 0].numpy()
        acc["default"].update(d, gt)
        mean = float(np.nanmean(np.where(gt > 0, gt, np.nan)))
        acc["constant"].update(np.full_like(gt, mean), gt)
        recon = recon_t[0, 0].numpy().astype(np.float32)
        count = voxel[0].abs().sum(0).numpy()
        for name, (a, b) in representations(gray, recon, count).items():
            with torch.no_grad():
                pair = torch.from_numpy(a)[None, None], torch.from_numpy(b)[None, None]
                d = gray_net.left_disparity(*pair)[0, 0].numpy()
            acc[name].update(d, gt)
    out = {}
    for row, a in acc.items():
        overall = a.result()["overall"]
        out[row] = {"epe": overall["epe"], "bad3": overall["bad3"]}
    return {"frames": len(samples), "rows": out}


def page(result: dict) -> str:
    splits = list(result["splits"])
    lines = [
        "<!-- written by scripts/results_zero_shot.py; do not edit by hand -->",
        "",
        "## A zero-shot path: the intensity-intensity net on cross-modal images",
        "",
        f"`{result['script']}` ({result['seconds']:.0f} s). The shipped `pretrain-gray` net "
        "(trained on intensity pairs only) matches each pair of representations, no training on "
        "events; `default` on its own inputs and a constant at each frame's mean true disparity "
        "(the floor) beside them. EPE in pixels (bad3 in percent). Validation splits only: the "
        "path would be adopted if it beat `default` on both.",
        "",
        "| left \\| right | "
        + " | ".join(f"{s} ({result['splits'][s]['frames']})" for s in splits)
        + " |",
        "|---|" + "---|" * len(splits),
    ]
    for row in ("default", "constant", *REPRESENTATIONS):
        cells = " | ".join(
            f"{result['splits'][s]['rows'][row]['epe']:.3f} "
            f"({100 * result['splits'][s]['rows'][row]['bad3']:.1f})"
            for s in splits
        )
        name = row.replace("|", "\\|")
        lines.append(f"| {'`' + row + '`' if row in ('default', 'constant') else name} | {cells} |")
    lines += ["", f"Adopted: {result['verdict']}", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-root", type=Path, default=ROOT / "data")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)

    import results_transfer

    from evstereo.data.synthetic import SyntheticStereo
    from evstereo.fileio import write_result_files
    from evstereo.pipeline import StereoPipeline

    start = time.perf_counter()
    gray_net = StereoPipeline.load("pretrain-gray")
    event_model = StereoPipeline.load("default")
    history = event_model.inputs.recon_history
    splits = {
        "synth-target-val": SyntheticStereo(
            args.data_root / "synth-target-val", history_windows=history
        ),
        "natural-val": results_transfer.natural_val(),
    }
    result: dict = {"splits": {}}
    for name, samples in splits.items():
        result["splits"][name] = run_split(samples, gray_net, event_model)
        print(name, {k: round(v["epe"], 3) for k, v in result["splits"][name]["rows"].items()})
    beats = [
        rep
        for rep in REPRESENTATIONS
        if all(
            s["rows"][rep]["epe"] < s["rows"]["default"]["epe"] for s in result["splits"].values()
        )
    ]
    result["verdict"] = (
        f"{', '.join(beats)} beat `default` on both validation splits"
        if beats
        else "no; no representation beats `default` on both validation splits, so the test "
        "split and the real pairs were not read"
    )
    given = argv if argv is not None else sys.argv[1:]
    result["script"] = ("uv run python scripts/results_zero_shot.py " + " ".join(given)).strip()
    result["seconds"] = time.perf_counter() - start
    write_result_files(args.out, "zero_shot", result, page(result))
    print(f"wrote {args.out / 'zero_shot.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
