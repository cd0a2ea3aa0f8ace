"""Ship a finished stereo run as a named model of evstereo, with a card that says how it was
chosen and what it scored on the test split (read once, here).

    uv run python scripts/ship_model.py RUN --as NAME --chosen-on TEXT \
        [--test-dir data/synth-target-test]

Writes ``src/evstereo/weights/stereo-NAME.safetensors`` and its card ``stereo-NAME.json``
(:func:`evstereo.stereo.weights.export_weights`), and adds to the card a ``shipped`` block:
the run's config, ``chosen_on`` (the validation split and criterion that chose it: never a
test figure), the run's last validation figures and the test figures of the synthetic test
split, on the right input of its card (an intensity-intensity model on the split's right
gray frames).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.eval import evaluate_stereo  # noqa: E402
from evstereo.fileio import write_text_atomic  # noqa: E402
from evstereo.stereo.weights import card_path, export_weights, read_card  # noqa: E402

WEIGHTS_DIR = ROOT / "src" / "evstereo" / "weights"


def last_validation(run: Path) -> dict | None:
    """The last ``"kind": "val"`` entry of the run's metrics log."""
    log = run / "metrics.jsonl"
    if not log.is_file():
        return None
    entries = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    vals = [e for e in entries if e.get("kind") == "val"]
    return vals[-1] if vals else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a finished run folder")
    parser.add_argument("--as", dest="name", required=True, help="the model's name")
    parser.add_argument(
        "--chosen-on", required=True, help="the validation split and criterion that chose it"
    )
    parser.add_argument("--test-dir", type=Path, default=ROOT / "data" / "synth-target-test")
    parser.add_argument("--config", default=None, help="the run's config (as given to train)")
    parser.add_argument("--dest", type=Path, default=WEIGHTS_DIR)
    args = parser.parse_args(argv)
    test = evaluate_stereo(args.run, args.test_dir, batch_size=4)
    target = export_weights(args.run, args.dest, f"stereo-{args.name}")
    shipped = read_card(target)
    given = argv if argv is not None else sys.argv[1:]
    shipped["shipped"] = {
        "name": args.name,
        "config": args.config,
        "chosen_on": args.chosen_on,
        "validation": last_validation(args.run),
        "test": {
            "dataset": args.test_dir.name,
            "right_input": test["right_input"],
            "n_frames": test["n_frames"],
            **{k: test[k] for k in ("epe", "bad1", "bad3", "bad5")},
        },
        "script": "uv run python scripts/ship_model.py " + shlex.join(map(str, given)),
    }
    shipped.pop("exported_from", None)  # a path on the machine that made it
    write_text_atomic(card_path(target), json.dumps(shipped, indent=2) + "\n")
    print(f"shipped {target.name}: test EPE {test['epe']:.3f} on {test['n_frames']} frames")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
