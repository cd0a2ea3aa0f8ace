"""Evaluate the reconstructors (filter, firenet, e2vid; firenet also in bfloat16; FireNet trained longer when its run is here) on unseen synthetic sequences and write
docs/results/recon.json, docs/results/recon.md and the results block of docs/reconstruction.md.

    uv run python scripts/results_recon.py \
        --data data/synth-target-test --data data/recon-test

For every data set and model it runs `evstereo eval recon` three times: over the whole stream
(recurrently, one window between consecutive frames: the goal figure), with every frame from
a fresh state on the 50 ms of events before it (how the stereo trainer feeds a reconstructor
by default), and the same after the five 50 ms windows before that one (the stereo trainer's
`data.recon_history: 5`). With --previews it also writes small PNG previews to docs/images/recon/. Every
number in the written files comes from those runs.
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

MODELS = ("filter", "firenet", "e2vid", "firenet@bfloat16", "firenet-long")
"""Models to evaluate; ``NAME@PRECISION`` runs NAME with ``--precision PRECISION``."""
RUN_MODELS = {"firenet-long": "runs/recon-firenet-long/model.safetensors"}
"""Models that are not shipped: their run's weights (``configs/recon/train-firenet-long.yaml``,
the Table 1 ``FireNet longer`` rows), evaluated when present."""
MODES = {"stream": (None, 0), "window_50ms": (50.0, 0), "window_50ms_history5": (50.0, 5)}
"""Mode name: (``--window-ms``, ``--history``)."""
GOAL_MARGIN = 0.10
BEGIN, END = "<!-- results_recon:begin -->", "<!-- results_recon:end -->"


def run_eval(
    model: str, data: str, window_ms: float | None, history: int, out: Path
) -> tuple[dict, str]:
    name, _, precision = model.partition("@")
    name = str(ROOT / RUN_MODELS[name]) if name in RUN_MODELS else name
    command = ["evstereo", "eval", "recon", "--model", name, "--data", data]
    if precision:
        command += ["--precision", precision]
    if window_ms is not None:
        command += ["--window-ms", f"{window_ms:g}"]
    if history:
        command += ["--history", str(history)]
    command += ["--json", out.name]
    env = {**os.environ, "EVSTEREO_NO_PROGRESS": "1", "OMP_NUM_THREADS": "1"}
    executable = str(Path(sys.executable).parent / "evstereo")  # the venv's console script
    # it runs in a scratch folder: the data path as given, resolved from here
    run = [str(Path(data).resolve()) if arg == data else arg for arg in command[1:]]
    subprocess.run([executable, *run], cwd=out.parent, check=True, env=env)
    return json.loads(out.read_text(encoding="utf-8")), shlex.join(command).replace(
        str(ROOT) + "/", ""
    )


def card_summary(model: str) -> dict:
    model = model.partition("@")[0]
    if model == "filter":
        return {"parameters": 0, "architecture": "non-learned high-pass filter"}
    from evstereo.recon.weights import read_card, shipped_weights_path

    path = ROOT / RUN_MODELS[model] if model in RUN_MODELS else shipped_weights_path(model)
    card = read_card(path)
    arch = card["architecture"]
    return {
        "parameters": card["parameters"],
        "architecture": ", ".join(f"{k}={v}" for k, v in arch.items()),
        "train_command": card["command"],
        "train_steps": card.get("training", {}).get("steps"),
        "train_minutes": card.get("training", {}).get("session_minutes"),
    }


def fragment(summary: dict) -> str:
    lines = [
        "## Reconstruction quality",
        "",
        "Written by `uv run python scripts/results_recon.py` (do not edit). SSIM (11x11 Gaussian "
        "window, sigma 1.5) and MSE of each reconstruction against the simulator's sharp right "
        "gray frame, averaged over all frames; *affine* = after a per-frame least-squares fit "
        "`a * output + b` (events give intensity only up to scale and offset). *stream*: the "
        "whole sequence recurrently from the initial state; *window 50 ms*: every frame from a "
        "fresh state on the 50 ms of events before it (the stereo trainer's default); *window "
        "50 ms history 5*: the same after the five 50 ms windows before it (the stereo "
        "trainer's `data.recon_history: 5`). The goal "
        f"figure is the plain SSIM in stream mode: each learned net >= filter + {GOAL_MARGIN}.",
        "",
        "| data | mode | model | frames | SSIM | MSE | SSIM affine | MSE affine | command |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in summary["rows"]:
        lines.append(
            f"| {Path(row['data']).name} | {row['mode']} | {row['model']} | {row['frames']} | "
            f"{row['ssim']:.3f} | {row['mse']:.4f} | {row['ssim_affine']:.3f} | "
            f"{row['mse_affine']:.4f} | `{row['command']}` |"
        )
    lines += [
        "",
        "| data | model | SSIM gain over filter (stream) | goal met |",
        "|---|---|---|---|",
    ]
    for goal in summary["goal"]:
        met = "yes" if goal["met"] else "no"
        lines.append(
            f"| {Path(goal['data']).name} | {goal['model']} | {goal['gain']:+.3f} | {met} |"
        )
    lines += ["", "| model | parameters | architecture | training |", "|---|---|---|---|"]
    for name, card in summary["models"].items():
        train = (
            f"`{card['train_command']}` ({card['train_steps']} steps, {card['train_minutes']} min)"
            if "train_command" in card
            else "-"
        )
        lines.append(f"| {name} | {card['parameters']} | {card['architecture']} | {train} |")
    lines += ["", f"Machine: {summary['machine']}.", ""]
    return "\n".join(lines)


def write_previews(data: str, out_dir: Path) -> None:
    """GT | filter | firenet | e2vid for the last frame of the first two test sequences, and
    reconstructions of the real DVXplorer sample (when present)."""
    import numpy as np

    from evstereo.recon.data import load_sequences
    from evstereo.recon.evaluate import reconstruct_sequence, resolve_reconstructor
    from evstereo.viz import contact_sheet, save_png

    out_dir.mkdir(parents=True, exist_ok=True)
    recs = {m: resolve_reconstructor(m) for m in MODELS if "@" not in m and m not in RUN_MODELS}
    tiles = []
    for seq in load_sequences(data, limit=2):
        tiles.append(seq.targets[-1])
        for rec in recs.values():
            tiles.append(reconstruct_sequence(rec, seq)[-1])
    save_png(out_dir / "synthetic.png", contact_sheet(tiles, columns=1 + len(recs)))
    real = ROOT.parent / "shared" / "data" / "real-events" / "sample.aedat4"
    if real.is_file():
        from evstereo.events import read

        events = read(real)
        t = np.arange(int(events.t[0]) + 50_000, int(events.t[-1]), 50_000)
        tiles = [rec.reconstruct(events, t)[-1] for rec in recs.values()]
        save_png(out_dir / "real-dvxplorer.png", contact_sheet(tiles, columns=len(recs)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", action="append", required=True, help="test set (repeatable)")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    parser.add_argument("--doc", type=Path, default=ROOT / "docs" / "reconstruction.md")
    parser.add_argument("--models", nargs="+", default=list(MODELS))
    parser.add_argument("--previews", action="store_true", help="write docs/images/recon/*.png")
    args = parser.parse_args(argv)
    for model, path in RUN_MODELS.items():
        if model in args.models and not (ROOT / path).is_file():
            print(f"{model}: left out, {path} is absent (train it first)")
            args.models.remove(model)

    import torch

    torch.set_num_threads(1)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for data in args.data:
            for mode, (window_ms, history) in MODES.items():
                for model in args.models:
                    out = Path(tmp) / f"recon-{model}-{Path(data).name}-{mode}.json"
                    result, command = run_eval(model, data, window_ms, history, out)
                    rows.append(
                        {**result, "model": model, "data": data, "mode": mode, "command": command}
                    )
    goal = []
    for data in args.data:
        stream = {r["model"]: r for r in rows if r["data"] == data and r["mode"] == "stream"}
        for model in ("firenet", "e2vid", "firenet@bfloat16", *RUN_MODELS):
            if model in stream and "filter" in stream:
                gain = stream[model]["ssim"] - stream["filter"]["ssim"]
                goal.append(
                    {
                        "data": data,
                        "model": model,
                        "gain": round(gain, 4),
                        "met": bool(gain >= GOAL_MARGIN),
                    }  # fmt: skip
                )
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    summary = {
        "goal_metric": "ssim (plain), stream mode",
        "goal_margin": GOAL_MARGIN,
        "rows": rows,
        "goal": goal,
        "models": {m: card_summary(m) for m in args.models if "@" not in m},
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, load average {load:.1f}",
        "git_revision": subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / "recon.json", json.dumps(summary, indent=2) + "\n")
    text = fragment(summary)
    write_text_atomic(args.out / "recon.md", text)
    if args.doc.is_file():
        doc = args.doc.read_text(encoding="utf-8")
        if BEGIN in doc and END in doc:
            head, rest = doc.split(BEGIN, 1)
            _, tail = rest.split(END, 1)
            body = text.split("\n", 2)[2]  # without the fragment's heading
            write_text_atomic(args.doc, f"{head}{BEGIN}\n{body}\n{END}{tail}")
    if args.previews:
        write_previews(args.data[0], ROOT / "docs" / "images" / "recon")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
