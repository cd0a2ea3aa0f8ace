"""Choose the guidance of ``<model>+guided`` on the validation splits, never on the real pairs.

Guided matching (:mod:`evstereo.stereo.guidance`, :mod:`evstereo.eval.guided`) raises the
shipped ``default``'s finest matching scores near SGBM's confident matches of the same event
window. Its settings, ``strength`` and ``width`` (round 1), whether the hints must agree
over several windows (round 2) and the hint matcher's block and uniqueness ratio (round 3),
are chosen here on the two validation
splits the shipped models are chosen on (``scripts/results_transfer.py``): ``natural-val`` (64
natural pairs with events) and ``target-val`` (the synthetic target scenes).

The rule, the transfer rule's: every cell's score is the mean over the two splits of its EPE
divided by the unguided model's; the lowest score becomes the default
(``DEFAULT_STRENGTH``, ``DEFAULT_WIDTH`` and the ``DEFAULT_*`` of ``evstereo.eval.guided``) if it is at most :data:`RULE_RATIO`, else guidance
would ship off. Before this script, a prototype tried the same splits (target-val /
natural-val) with the Gaussian added at every scale of the pyramid: 3.003 / 10.516 at strength
1, 5.309 / 10.116 at 3 and 9.179 / 9.519 at 10 (width 1), against 2.855 / 10.349 at the
finest scale alone with strength 2; it also tried a few of the cells below. The grid covers the
range it pointed at. The synthetic test split (``target-test``) is scored for the unguided model and the
pick only, after the choice, to check the issue's "no worse on the synthetic test".

Writes ``docs/results/guidance_val.{md,json}``.

    uv run python scripts/tune_guidance.py [--data-root data]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

STRENGTHS = (1.0, 2.0, 3.0, 4.0)
WIDTHS = (1.0, 2.0)
AGREEMENTS = ((2, 1.0), (2, 2.0), (3, 1.0), (3, 2.0))
"""Round 2: ``(agreement_windows, agreement_px)`` at round 1's best strength and width."""
HINT_SGBM = ((7, 10), (11, 10), (15, 10), (21, 10), (7, 5), (11, 5), (15, 5), (21, 5))
"""Round 3: the hint matcher's ``(block_px, uniqueness)`` at round 1's best (round 1 and 2 ran
SGBM's defaults, 5 and 10)."""
RULE_RATIO = 0.95
MODEL = "default"


def cells() -> list[tuple[float, float]]:
    """``(strength, width)`` of every round-1 cell, the unguided model first."""
    return [(0.0, 1.0)] + [(s, w) for s in STRENGTHS for w in WIDTHS]


def evaluate(matcher, splits: dict, row: dict, floor_of=None) -> dict:
    """``row`` with the matcher's EPE on every split (``floor_of`` collects the constant)."""
    from evstereo.eval import evaluate_stereo

    for split, data in splits.items():
        floor = None if floor_of is None else floor_of.setdefault(split, ConstantFloor())
        row[split] = evaluate_stereo(matcher, data, on_frame=floor)["epe"]
    return row


class ConstantFloor:
    """``on_frame`` of :func:`evstereo.eval.evaluate_stereo`: a constant at each frame's mean
    true disparity, scored as the matcher is (:class:`evstereo.eval.metrics.MetricsAccumulator`)."""

    def __init__(self) -> None:
        from evstereo.eval.metrics import MetricsAccumulator

        self.accumulator = MetricsAccumulator()

    def __call__(self, frame) -> None:
        import numpy as np

        truth = frame.ground_truth
        valid = np.isfinite(truth) & (truth > 0)
        if valid.any():
            constant = np.full_like(truth, truth[valid].mean())
            self.accumulator.update(constant, truth, sequence=frame.sequence)

    def epe(self) -> float:
        return float(self.accumulator.result()["overall"]["epe"])


def score(row: dict, base: dict) -> float:
    """The transfer rule's score: mean over both splits of EPE relative to the unguided row."""
    return 0.5 * (row["natural_val"] / base["natural_val"] + row["target_val"] / base["target_val"])


def page(result: dict) -> str:
    """The Markdown page of a result."""
    rows, base = result["rows"], result["rows"][0]
    lines = [
        "<!-- written by scripts/tune_guidance.py; do not edit by hand -->",
        "",
        "## Guided matching: strength and width, chosen on the validation splits",
        "",
        f"`uv run python scripts/tune_guidance.py` ({result['seconds']:.0f} s on "
        f"{result['machine']}). `{MODEL}+guided`: `{MODEL}`'s finest correlation volume raised "
        "near the confident matches of SGBM on the signed voxel sum of the same window "
        "(holes left out), no training. EPE in pixels; `score` is the mean over both splits "
        "of the EPE relative to the unguided row (the transfer rule). Floors beside them: a "
        "constant at each frame's mean true disparity, and `sgbm-voxel` with its holes filled.",
        "",
        "| round | strength | width | hints agree over | hint SGBM block, uniqueness | "
        "natural-val | target-val | score |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        label = "0 (unguided)" if r["strength"] == 0 else f"{r['strength']:g}"
        agree = (
            "1 window (no check)"
            if r["agreement_windows"] == 1
            else f"{r['agreement_windows']} windows, {r['agreement_px']:g} px"
        )
        hint = f"{r.get('hint_block_px', 5)}, {r.get('hint_uniqueness', 10)}"
        lines.append(
            f"| {r['round']} | {label} | {r['width']:g} | {agree} | {hint} | "
            f"{r['natural_val']:.3f} | {r['target_val']:.3f} | {score(r, base):.3f} |"
        )
    for name, floor in result["floors"].items():
        lines.append(
            f"| | `{name}` | | | | {floor['natural_val']:.3f} | {floor['target_val']:.3f} | |"
        )
    pick = result["pick"]
    lines += [
        "",
        f"Rule: the lowest score becomes the default if it is at most {RULE_RATIO}. Lowest: "
        f"strength {pick['strength']:g}, width {pick['width']:g}, hints of "
        f"{pick['agreement_windows']} window(s), hint SGBM block {pick.get('hint_block_px', 5)} "
        f"and uniqueness {pick.get('hint_uniqueness', 10)}, score {pick['score']:.3f}: "
        + ("**adopted**." if pick["adopted"] else "not adopted (guidance ships off)."),
        "",
        "Round 2 (hints kept only where SGBM's matches on the model's window and the windows of "
        "the same length before it agree, at round 1's best strength and width) was added "
        "after the real-image benchmark had been read with round 1's pick, where the guided "
        "row lost on the tsukuba cases; it is on the page either way, and the rule reads only "
        "these validation columns. Round 3 (the hint matcher's block and uniqueness ratio, at "
        "round 1's best) was added later in the same session, after a prototype on these "
        "splits had shown larger blocks scoring better; the real figures had been read by then "
        "too.",
        "",
        "After the choice, the synthetic test split (`synth-target-test`; the issue asks for "
        f"no worse than today): unguided {result['test']['unguided']:.3f}, the pick "
        f"{result['test']['pick']:.3f}.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-root", type=Path, default=ROOT / "data")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)

    from results_transfer import natural_val
    from tqdm import tqdm

    from evstereo.eval import evaluate_stereo
    from evstereo.eval.guided import GuidedMatcher
    from evstereo.eval.sgbm_stereo import SgbmStereo
    from evstereo.fileio import write_text_atomic
    from evstereo.pipeline import StereoPipeline

    start = time.time()
    natural = natural_val()
    target_val = args.data_root / "synth-target-val"
    pipe = StereoPipeline.load(MODEL)
    splits = {"natural_val": natural, "target_val": target_val}
    rows, constant = [], {}
    for strength, width in tqdm(cells(), desc="guidance, round 1"):
        matcher = pipe if strength == 0 else GuidedMatcher(pipe, strength=strength, width=width)
        row = {"round": 1, "strength": strength, "width": width, "agreement_windows": 1}
        rows.append(evaluate(matcher, splits, row, constant if strength == 0 else None))
    first = min(rows[1:], key=lambda r: score(r, rows[0]))
    for windows, px in tqdm(AGREEMENTS, desc="guidance, round 2"):
        matcher = GuidedMatcher(pipe, strength=first["strength"], width=first["width"],
                                agreement_windows=windows, agreement_px=px)  # fmt: skip
        row = {"round": 2, "strength": first["strength"], "width": first["width"],
               "agreement_windows": windows, "agreement_px": px}  # fmt: skip
        rows.append(evaluate(matcher, splits, row))
    for block, uniqueness in tqdm(HINT_SGBM, desc="guidance, round 3"):
        matcher = GuidedMatcher(pipe, strength=first["strength"], width=first["width"],
                                hint_block_px=block, hint_uniqueness=uniqueness)  # fmt: skip
        row = {"round": 3, "strength": first["strength"], "width": first["width"],
               "agreement_windows": 1, "hint_block_px": block,
               "hint_uniqueness": uniqueness}  # fmt: skip
        rows.append(evaluate(matcher, splits, row))
    sgbm = SgbmStereo("voxel", fill=True, max_disp_px=pipe.max_disp_px)
    floors = {
        "constant": {split: floor.epe() for split, floor in constant.items()},
        "sgbm-voxel": {split: evaluate_stereo(sgbm, data)["epe"] for split, data in splits.items()},
    }
    best = min(rows[1:], key=lambda r: score(r, rows[0]))
    pick = {**best, "score": score(best, rows[0])}
    pick["adopted"] = pick["score"] <= RULE_RATIO
    test = args.data_root / "synth-target-test"
    chosen = GuidedMatcher(pipe, strength=best["strength"], width=best["width"],
                           agreement_windows=best["agreement_windows"],
                           agreement_px=best.get("agreement_px", 1.0),
                           hint_block_px=best.get("hint_block_px", 5),
                           hint_uniqueness=best.get("hint_uniqueness", 10))  # fmt: skip
    result = {
        "model": MODEL,
        "rows": rows,
        "floors": floors,
        "pick": pick,
        "test": {
            "unguided": evaluate_stereo(pipe, test)["epe"],
            "pick": evaluate_stereo(chosen, test)["epe"],
        },
        "seconds": time.time() - start,
        "machine": f"Python {platform.python_version()}, {platform.machine()}",
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / "guidance_val.json", json.dumps(result, indent=2) + "\n")
    write_text_atomic(args.out / "guidance_val.md", page(result))
    print(page(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
