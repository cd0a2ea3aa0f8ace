"""Choose edge-sgbm's event image and block size on the synthetic validation split, then report
the choice on the test split; writes docs/results/edge_sgbm.json and docs/results/edge_sgbm.md.

    uv run evstereo simulate --config configs/sim/synth-target-val.yaml --out data/synth-target-val
    uv run python scripts/tune_edge_sgbm.py --val data/synth-target-val --test data/synth-target-test

The validation split has seeds of its own (``configs/sim/synth-target-val.yaml``); the test split
and the real pairs play no part in the choice. The script says whether the defaults of
:class:`evstereo.eval.edge_sgbm.EdgeSgbm` are the validation winner.
"""

from __future__ import annotations

import argparse
import itertools
import json
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.eval.edge_sgbm import EVENT_IMAGES, EdgeSgbm  # noqa: E402
from evstereo.eval.stereo_eval import evaluate_stereo  # noqa: E402
from evstereo.fileio import write_text_atomic  # noqa: E402

BLOCK_SIZES = (5, 7, 9, 11)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--val", default="data/synth-target-val")
    parser.add_argument("--test", default="data/synth-target-test")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)
    val_rows = []
    for kind, block in itertools.product(EVENT_IMAGES, BLOCK_SIZES):
        figures = evaluate_stereo(EdgeSgbm(event_image=kind, block_size=block), args.val)
        val_rows.append({"event_image": kind, "block_size": block, **_figures(figures)})
        print(f"val {kind:<12} block {block:2d}: EPE {figures['epe']:.3f}")
    best = min(val_rows, key=lambda r: r["epe"])
    default = EdgeSgbm()
    is_default = (best["event_image"], best["block_size"]) == (
        default.event_image,
        default.block_size,
    )
    test_rows = []
    for kind in EVENT_IMAGES:
        figures = evaluate_stereo(
            EdgeSgbm(event_image=kind, block_size=best["block_size"]), args.test
        )
        test_rows.append(
            {"event_image": kind, "block_size": best["block_size"], **_figures(figures)}
        )
        print(f"test {kind:<12} block {best['block_size']}: EPE {figures['epe']:.3f}")
    script = "uv run python scripts/tune_edge_sgbm.py " + shlex.join(argv or sys.argv[1:])
    result = {
        "script": script.strip(),
        "val": args.val,
        "test": args.test,
        "chosen": {"event_image": best["event_image"], "block_size": best["block_size"]},
        "defaults_are_chosen": is_default,
        "val_rows": val_rows,
        "test_rows": test_rows,
    }
    write_text_atomic(args.out / "edge_sgbm.json", json.dumps(result, indent=2) + "\n")
    write_text_atomic(args.out / "edge_sgbm.md", fragment(result))
    if not is_default:
        print("warning: EdgeSgbm's defaults are not the validation winner; update them")
    print(f"wrote {args.out / 'edge_sgbm.json'} and {args.out / 'edge_sgbm.md'}")
    return 0


def _figures(result: dict) -> dict:
    return {k: result[k] for k in ("epe", "bad1", "bad3", "n_frames")}


def fragment(result: dict) -> str:
    chosen = result["chosen"]
    lines = [
        "## edge-sgbm: the choice of event image",
        "",
        f"Written by `{result['script']}` (do not edit). `edge-sgbm` matches the left "
        "log-gradient magnitude against an event image of the right window (50 ms) with OpenCV "
        f"SGBM. Chosen on the validation split `{result['val']}` (seeds of its own): "
        f"**{chosen['event_image']}**, block {chosen['block_size']}"
        + (" (the shipped defaults)." if result["defaults_are_chosen"] else " (NOT the defaults).")
        + " EPE in pixels over valid ground truth; bad-k in percent.",
        "",
        "| split | event image | block | frames | EPE px | bad1 % | bad3 % |",
        "|---|---|---|---|---|---|---|",
    ]
    for split, rows in (("val", result["val_rows"]), ("test", result["test_rows"])):
        for r in rows:
            lines.append(
                f"| {split} | {r['event_image']} | {r['block_size']} | {r['n_frames']} "
                f"| {r['epe']:.3f} | {100 * r['bad1']:.1f} | {100 * r['bad3']:.1f} |"
            )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
