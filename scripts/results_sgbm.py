"""Evaluate the SGBM anchor on a synthetic test set and write docs/results/sgbm.json and
docs/results/sgbm.md.

    uv run python scripts/results_sgbm.py --data data/synth-target-test

It runs `evstereo eval stereo --model sgbm` once per right input (the voxel grid's signed sum;
the filter, FireNet and E2VID reconstructions, the issue's anchor being SGBM on the
reconstruction the stereo rows use; FireNet and E2VID after five earlier windows; and the
right sensor's gray frame, an upper-bound-style input that no event camera gives) and collects
the JSON files. Every number in the written files comes from those runs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.fileio import write_text_atomic  # noqa: E402
from evstereo.pipeline import right_input_label  # noqa: E402

FIRENET_LONG = "runs/recon-firenet-long/model.safetensors"
"""FireNet trained about 8x longer (``configs/recon/train-firenet-long.yaml``), not shipped."""
FIRENET_LONG_TUNED = "runs/table1/all-star-pf-h5-fl-joint-all/recon.safetensors"
"""That FireNet after fine-tuning with the stereo net (``data.recon_trainable``)."""

RIGHT_INPUTS = {
    ("voxel", 0, None): "the voxel grid's signed sum (no reconstruction)",
    ("recon:filter", 0, None): "the non-learned high-pass filter reconstruction",
    ("recon:firenet", 0, None): "the shipped FireNet reconstruction, one window from a fresh state",
    ("recon:e2vid", 0, None): "the shipped E2VID reconstruction, one window from a fresh state",
    ("recon:firenet", 5, None): "the shipped FireNet reconstruction after 5 earlier windows",
    ("recon:e2vid", 5, None): "the shipped E2VID reconstruction after 5 earlier windows",
    ("recon:firenet", 5, FIRENET_LONG): "FireNet trained about 8x longer "
    "(`configs/recon/train-firenet-long.yaml`, its run's weights) after 5 earlier windows",
    ("recon:firenet", 5, FIRENET_LONG_TUNED): "that FireNet as fine-tuned with the stereo net "
    "in the Table 1 row `all* (full pretrain, 5-window history, FireNet longer, fine-tuned "
    "throughout)`, after 5 earlier windows",
    ("gray", 0, None): "the right sensor's gray frame (simulator ground truth: an "
    "upper-bound-style input)",
}
"""``(right, recon_history, recon_weights)`` -> what the input is; a row whose weights are
absent (their run not trained here) is left out with a message."""


def run_eval(
    data: str, right: str, history: int, weights: str | None, out: Path, limit: int | None
) -> dict:
    command = ["evstereo", "eval", "stereo", "--model", "sgbm", "--data", data]
    command += ["--right", right]
    if history:
        command += ["--recon-history", str(history)]
    if weights is not None:
        command += ["--recon-weights", weights]
    command += ["--json", str(out)]
    if limit is not None:
        command += ["--limit", str(limit)]
    subprocess.run(
        [sys.executable, "-c", "from evstereo.cli import run; run()", *command[1:]],
        check=True,
        cwd=ROOT,
        env={**os.environ, "EVSTEREO_NO_PROGRESS": "1"},
    )
    result = json.loads(out.read_text(encoding="utf-8"))
    result["command"] = shlex.join(command).replace(str(out), out.name)
    result["right"], result["recon_history"] = right, history
    result["recon_weights"] = weights
    return result


def fragment(rows: list[dict], data: str) -> str:
    lines = [
        "## SGBM anchor",
        "",
        "Written by `uv run python scripts/results_sgbm.py` (do not edit). OpenCV StereoSGBM "
        "(SGBM_3WAY, block 5, P1 = 8·25, P2 = 32·25, uniqueness 10, speckle 100/2, 48 "
        "disparities), left frame luminance against the right input below; invalid SGBM pixels "
        "filled along the row with the smaller neighbour. Figures over valid ground-truth pixels "
        f"of `{data}`; bad-k in percent.",
        "",
        "| right input | frames | EPE px | bad1 % | bad3 % | bad5 % | SGBM invalid % | command |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['right_input']} "
            f"({RIGHT_INPUTS[row['right'], row['recon_history'], row['recon_weights']]}) "
            f"| {row['n_frames']} "
            f"| {row['epe']:.3f} | {100 * row['bad1']:.2f} | {100 * row['bad3']:.2f} "
            f"| {100 * row['bad5']:.2f} | {100 * row['sgbm']['invalid_fraction']:.1f} "
            f"| `{row['command']}` |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/synth-target-test")
    parser.add_argument("--limit", type=int, default=None, help="frames per run (default all)")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, (right, history, weights) in enumerate(RIGHT_INPUTS):
            if weights is not None and not (ROOT / weights).is_file():
                print(f"{right} with {weights}: left out, the weights are absent")
                continue
            name = right_input_label(right, history).replace(":", "-").replace("+", "-")
            out = Path(tmp) / f"sgbm-{k}-{name.replace(' ', '-')}.json"
            rows.append(run_eval(args.data, right, history, weights, out, args.limit))
            print(f"{rows[-1]['right_input']}: EPE {rows[-1]['epe']:.3f} px")
    summary = {
        "dataset": args.data,
        "script": "uv run python scripts/results_sgbm.py " + shlex.join(argv or sys.argv[1:]),
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
        "rows": [
            {
                "name": "sgbm",
                "right_input": row["right_input"],
                "recon": row["right"].split(":", 1)[1]
                if row["right"].startswith("recon:")
                else "none",
                "recon_history": row["recon_history"],
                "recon_weights": row["recon_weights"],
                "network": "sgbm",
                **{k: row[k] for k in ("epe", "bad1", "bad3", "bad5", "d1", "n_valid", "n_frames")},
                "command": row["command"],
                "evaluation": row,
            }
            for row in rows
        ],
    }
    write_text_atomic(args.out / "sgbm.json", json.dumps(summary, indent=2) + "\n")
    write_text_atomic(args.out / "sgbm.md", fragment(rows, args.data))
    print(f"wrote {args.out / 'sgbm.json'} and {args.out / 'sgbm.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
