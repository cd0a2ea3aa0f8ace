"""Guided prediction after adaptation, on the adaptation's validation protocol (no real pair).

``scripts/tune_adaptation.py`` builds natural pairs at 128x160 with the real benchmark's
protocol: ``default`` is adapted on a pair's ``pan`` events and scored on its ``jitter``,
``pan-shake`` and ``zoom`` events. This script adapts ``default`` with ``evstereo adapt``'s
defaults on the same pairs and scores the adapted model unguided and guided by SGBM's matches
(``<run>+guided``, :mod:`evstereo.eval.guided`), beside zero-shot ``default`` and
``default+guided``.

The rule, fixed before the first run: guided prediction is recommended after adaptation if the
guided mean over every pair and motion is at most :data:`RULE_RATIO` times the unguided one.

Each pair's figures are cached under ``--cache`` (one JSON per pair), so the pairs can run in
separate processes (``--pairs-from``, ``--threads 1``); every run rewrites
``docs/results/adaptation_val_guided.{md,json}`` from what the cache holds.

    uv run python scripts/check_guided_adaptation.py --pairs 6 [--steps 200]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from tune_adaptation import EVAL_MOTIONS, MODEL, SOURCE_MOTION, build_cases, cached, epe  # noqa: E402

RULE_RATIO = 0.95
ROWS = ("zero-shot", "zero-shot guided", "adapted", "adapted guided")


def pair_figures(index: int, steps: int) -> dict:
    """Every row's EPE on each evaluation motion of pair ``index``."""
    from evstereo.eval.guided import GuidedMatcher
    from evstereo.pipeline import StereoPipeline
    from evstereo.train.adapt import AdaptConfig, AdaptSample, adapt

    pair, cases = build_cases(index)
    events, t_end = cases[SOURCE_MOTION]
    config = AdaptConfig(steps=steps, minutes=None)
    result = adapt(MODEL, [AdaptSample(pair.left, events, t_end)], config, progress=False)
    plain = StereoPipeline.load(MODEL)
    matchers = {
        "zero-shot": plain,
        "zero-shot guided": GuidedMatcher(plain),
        "adapted": result.pipeline,
        "adapted guided": GuidedMatcher(result.pipeline),
    }
    out = {"pair": index, "steps": result.steps, "seconds": round(result.seconds, 1), "eval": {}}
    for motion in EVAL_MOTIONS:
        events, t_end = cases[motion]
        out["eval"][motion] = {
            row: epe(m.disparity(pair.left, events, t_end_us=t_end), pair.disparity_left)
            for row, m in matchers.items()
        }
    return out


def page(result: dict) -> str:
    means, lines = result["means"], []
    lines += [
        "<!-- written by scripts/check_guided_adaptation.py; do not edit by hand -->",
        "",
        "## Guided prediction after adaptation (the adaptation's validation protocol)",
        "",
        f"`{result['command']}`. Natural pairs of `scripts/tune_adaptation.py` (128x160, seed "
        "of their own, no real pair): `default` adapted with `evstereo adapt`'s defaults "
        f"({result['steps']} steps) on each pair's pan events, scored on its jitter, pan-shake "
        "and zoom events, unguided and guided by SGBM's matches (`+guided`); zero-shot "
        "`default` beside it. EPE in pixels, mean over pairs and motions.",
        "",
        "| row | mean EPE | pairs |",
        "|---|---|---|",
    ]
    for row in ROWS:
        lines.append(f"| {row} | {means[row]:.3f} | {result['pairs']} |")
    ratio = means["adapted guided"] / means["adapted"]
    lines += [
        "",
        f"Rule: guided prediction is recommended after adaptation if its mean is at most "
        f"{RULE_RATIO} times the unguided one. Ratio {ratio:.3f}: "
        + ("**recommended**." if ratio <= RULE_RATIO else "**not recommended**."),
        "",
        "| pair | motion | " + " | ".join(ROWS) + " |",
        "|---|---|" + "---|" * len(ROWS),
    ]
    for f in result["figures"]:
        for motion in EVAL_MOTIONS:
            e = f["eval"][motion]
            lines.append(
                f"| {f['pair']} | {motion} | " + " | ".join(f"{e[r]:.3f}" for r in ROWS) + " |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=6)
    parser.add_argument("--pairs-from", type=int, default=0, help="run pairs from this index")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--cache", type=Path, default=ROOT / "runs" / "adapt-val-guided")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    t0 = time.time()
    for index in range(args.pairs_from, args.pairs):
        cached(args.cache / f"steps{args.steps}" / f"pair{index}.json",
               lambda index=index: pair_figures(index, args.steps))  # fmt: skip
    figures = []
    for index in range(args.pairs):
        path = args.cache / f"steps{args.steps}" / f"pair{index}.json"
        if path.is_file():
            figures.append(json.loads(path.read_text()))
    if len(figures) < args.pairs:
        print(f"{len(figures)} of {args.pairs} pairs cached; the page waits for all")
        return 0
    means = {
        row: float(np.mean([f["eval"][m][row] for f in figures for m in EVAL_MOTIONS]))
        for row in ROWS
    }
    from evstereo.fileio import write_text_atomic

    result = {
        "command": f"uv run python scripts/check_guided_adaptation.py --pairs {args.pairs} "
        f"--steps {args.steps}",
        "steps": args.steps,
        "pairs": args.pairs,
        "means": means,
        "figures": figures,
        "seconds": round(time.time() - t0, 1),
    }
    write_text_atomic(args.out / "adaptation_val_guided.json", json.dumps(result, indent=2) + "\n")
    write_text_atomic(args.out / "adaptation_val_guided.md", page(result))
    print(page(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
