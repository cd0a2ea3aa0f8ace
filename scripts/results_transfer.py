"""Which stereo model transfers: candidates on two validation splits, the synthetic test split
and the real-image quick grid; writes docs/results/transfer.{md,json}.

    uv run python scripts/results_transfer.py --data DIR [--runs RUN ...] [--ship-rule]

Rows: the shipped models (``default``, ``firenet``, ...) and each run folder given. Columns:

* ``natural-val``: 64 natural pairs with events drawn from the validation seeds of
  :mod:`evstereo.sim.natural_pairs` (the right image moving into its pose; a split of its own);
* ``target-val``: ``data/synth-target-val`` (the validation split of the synthetic scenes);
* ``target-test``: ``data/synth-target-test``, read once per row, chooses nothing;
* ``real``: mean EPE over the 6 cases of the real-image benchmark's quick grid (real Middlebury
  left images and ground truth, right events simulated from the real right image), beside the
  ``constant`` and ``sgbm-voxel`` floors; reported, never used to choose.

The intensity-intensity nets (right input gray) get the real intensity pairs instead (both
benchmark scales of each scene), beside SGBM on the same pair and the constant.

The rule that picks the shipped ``default`` (and, among the intensity-intensity nets, the
shipped ``pretrain-gray``) is stated on the page and reads validation columns only: the lowest
mean over the two validation splits of the EPE relative to the shipped model of that kind; a
margin inside the seed spread of one-seed rows (:data:`SEED_SPREAD`) is reported as such and
replaces nothing. Supervised event nets are shown as the ceiling and never picked.
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from evstereo.config import from_dict  # noqa: E402
from evstereo.data.middlebury import read_middlebury, rescale_pair  # noqa: E402
from evstereo.eval import evaluate_stereo  # noqa: E402
from evstereo.eval.guided import split_guided  # noqa: E402
from evstereo.eval.real_benchmark import (  # noqa: E402
    BenchmarkGrid,
    build_matchers,
    case_metrics,
    intensity_sgbm,
    run_real_benchmark,
    summary,
)
from evstereo.eval.real_cases import DEFAULT_SCALES  # noqa: E402
from evstereo.fileio import write_text_atomic  # noqa: E402
from evstereo.images import gray_of  # noqa: E402
from evstereo.modelcard import read_card, sha256_of  # noqa: E402
from evstereo.pipeline import StereoPipeline, resolve_weights, shipped_stereo_names  # noqa: E402
from evstereo.train.config import DataConfig  # noqa: E402
from evstereo.train.data import VAL_SEED_OFFSET, GeneratedSamples  # noqa: E402

NATURAL_VAL_PAIRS = 64
BASELINES = {"events": "default", "intensity": "pretrain-gray"}
"""The shipped model of each kind: the rule's reference."""
SEED_SPREAD = 0.10
"""The relative EPE difference two seeds of one config gave in the one-seed Table 1 sweep (about
10-12 %): a smaller margin between one-seed rows is not a finding."""


def natural_val(right_input: str = "recon") -> GeneratedSamples:
    """The natural validation pairs: with the voxel windows every front end needs, or (right
    input ``gray``) the right image itself, for the intensity-intensity nets. Both are the
    same pairs (the validation seeds of a run with seed 0)."""
    fields = {"generator": "natural", "right_input": right_input, "crop": (96, 128)}
    if right_input != "gray":
        fields["recon_history"] = 5
    return GeneratedSamples(
        from_dict(DataConfig, fields),
        left_channels=3,
        with_ground_truth=True,
        seed=VAL_SEED_OFFSET,
        length=NATURAL_VAL_PAIRS,
        max_disp_px=48,
    )


def event_row(name: str, data_root: Path, real_dir: Path, natural) -> dict:
    """The columns of an event model."""
    row = {"model": name, "kind": "events"}
    row["natural_val"] = evaluate_stereo(name, natural)["epe"]
    row["target_val"] = evaluate_stereo(name, data_root / "synth-target-val")["epe"]
    row["target_test"] = evaluate_stereo(name, data_root / "synth-target-test")["epe"]
    models = [name, "constant", "sgbm-voxel"]
    result = run_real_benchmark(real_dir, models=models, grid=BenchmarkGrid.quick())
    means = {r["model"]: r["epe"] for r in summary(result["rows"])}
    row["real"] = means[name]
    row["real_constant"] = means["constant"]
    row["real_sgbm_voxel"] = means["sgbm-voxel"]
    return row


def gray_row(name: str, data_root: Path, real_dir: Path) -> dict:
    """The columns of an intensity-intensity net: synthetic splits and the real pairs."""
    row = {"model": name, "kind": "intensity"}
    row["natural_val"] = evaluate_stereo(name, natural_val("gray"))["epe"]
    row["target_val"] = evaluate_stereo(name, data_root / "synth-target-val")["epe"]
    row["target_test"] = evaluate_stereo(name, data_root / "synth-target-test")["epe"]
    net = build_matchers(["pretrain-gray"], pretrain_model=name)["pretrain-gray"]
    pairs = []
    for scene, scales in DEFAULT_SCALES.items():
        if not (real_dir / scene).is_dir():
            continue
        full = read_middlebury(real_dir / scene)
        for scale in scales:
            pair = rescale_pair(full, scale)
            truth = pair.disparity_left
            net_m = case_metrics(net.disparity(pair.left, gray_of(pair.right)), truth)
            sgbm_m = case_metrics(intensity_sgbm(pair), truth)
            const = np.full(truth.shape, np.nanmean(truth[truth > 0]), np.float32)
            H, W = pair.shape
            pairs.append(
                {
                    "pair": f"{scene}/{H}x{W}",
                    "net": net_m["epe"],
                    "sgbm": sgbm_m["epe"],
                    "sgbm_coverage": sgbm_m["coverage"],
                    "constant": case_metrics(const, truth)["epe"],
                }
            )
    row["real_pairs"] = pairs
    return row


def previous_rows(path: Path) -> dict[str, dict]:
    """The rows of an earlier ``transfer.json`` by model (none when it does not exist)."""
    if not path.is_file():
        return {}
    return {r["model"]: r for r in json.loads(path.read_text())["rows"]}


def seed_groups(rows: list[dict]) -> dict[str, list[dict]]:
    """Rows of one config (names equal once a ``-seed<K>`` suffix is removed), for the configs
    with two or more."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(re.sub(r"-seed\d+$", "", r["model"]), []).append(r)
    return {k: v for k, v in groups.items() if len(v) > 1}


def fmt(value) -> str:
    return "—" if value is None else f"{value:.3f}"


def pick(rows: list[dict], kind: str = "events") -> str | None:
    """The rule: the row of ``kind`` with the lowest mean over the validation splits of its
    EPE relative to the shipped model of that kind (:data:`BASELINES`); adds each row's
    ``val_score``."""
    base = next((r for r in rows if r["model"] == BASELINES[kind]), None)
    candidates = [r for r in rows if r["kind"] == kind and not is_ceiling(r)]
    if base is None or not candidates:
        return None
    for r in candidates:
        r["val_score"] = 0.5 * (
            r["natural_val"] / base["natural_val"] + r["target_val"] / base["target_val"]
        )
    return min(candidates, key=lambda r: r["val_score"])["model"]


def is_ceiling(row: dict) -> bool:
    """An event net trained with the ground truth of simulated pairs: the ceiling of the
    self-supervised rows, shown beside them and never shipped as ``default`` by the rule."""
    return row["kind"] == "events" and row.get("mode") == "supervised"


def pick_lines(rows: list[dict], picked: str | None, kind: str) -> list[str]:
    """What the rule's pick of ``kind`` means, in the page's words."""
    baseline = BASELINES[kind]
    lines = [
        "`val score`: the mean over the two validation splits of the EPE relative to "
        f"`{baseline}` (the shipped model of its kind); the rule ships the lowest. "
        + (f"It picks `{picked}`." if picked else "No row to pick from."),
        "",
    ]
    row = next((r for r in rows if r["model"] == picked), None)
    if row is None or row["model"] == baseline:
        return lines
    margin = 1.0 - row["val_score"]
    lines += [
        f"Its margin over `{baseline}` is {100 * margin:.1f} % of the validation EPE; "
        + (
            f"that is within the spread of two seeds of one config (about "
            f"{100 * SEED_SPREAD:.0f} %), and every row here is one seed, so the rule's "
            f"pick is not a finding and `{baseline}` is not replaced on it: means over "
            "seeds decide."
            if margin < SEED_SPREAD
            else f"more than the spread of two seeds of one config (about "
            f"{100 * SEED_SPREAD:.0f} %)."
        ),
        "",
    ]
    return lines


def reuse_lines(rows: list[dict]) -> list[str]:
    """A sentence naming the rows kept from an earlier run (``--reuse``), if any."""
    kept = [f"`{r['model']}`" for r in rows if r.get("reused")]
    if not kept:
        return []
    return [
        "Kept from an earlier run of this script, their weights unchanged (same sha256): "
        + ", ".join(kept)
        + ".",
        "",
    ]


def page(result: dict) -> str:
    rows = result["rows"]
    lines = [
        "## Which model transfers",
        "",
        f"Written by `{result['script']}` (do not edit). Every row is one seed. EPE in pixels.",
        "",
        *reuse_lines(rows),
        "Validation columns choose; `target-test` and `real` are read once and choose nothing. "
        "`natural-val`: 64 natural pairs with events from the validation seeds of "
        "`evstereo.sim.natural_pairs`; `target-val` and `target-test`: the synthetic scenes' "
        "validation and test splits; `real`: the mean over the 6 cases of the real-image "
        "benchmark's quick grid, with its floors `constant` and `sgbm-voxel` (SGBM on the "
        "voxel sum).",
        "",
        "### Event models",
        "",
        "| model | natural-val | target-val | val score | target-test | real | real `constant` "
        "| real `sgbm-voxel` |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in (r for r in rows if r["kind"] == "events"):
        label = f"`{r['model']}`" + (" (supervised: the ceiling)" if is_ceiling(r) else "")
        lines.append(
            f"| {label} | {fmt(r['natural_val'])} | {fmt(r['target_val'])} | "
            f"{fmt(r.get('val_score'))} | {fmt(r['target_test'])} | {fmt(r['real'])} | "
            f"{fmt(r['real_constant'])} | {fmt(r['real_sgbm_voxel'])} |"
        )
    lines += ["", *pick_lines(rows, result.get("picked"), "events")]
    if any(is_ceiling(r) for r in rows):
        lines += [
            "A row marked *supervised* was fine-tuned with the ground-truth disparity of "
            "simulated pairs (the paper's *upper* bound, on this generator's pairs): it shows "
            "what the net and the simulated events allow when the loss is not the limit, and "
            "the rule does not ship it (the library's models learn without ground truth).",
            "",
        ]
    groups = seed_groups([r for r in rows if r["kind"] == "events"])
    if groups:
        lines += [
            "### Seeds of one config",
            "",
            "Runs of one config that differ only in `--set seed=K` (folder `<run>-seed<K>`): the "
            "mean ± standard deviation over them, and the largest relative spread of their "
            "columns.",
            "",
            "| config | seeds | natural-val | target-val | target-test | real | spread |",
            "|---|---|---|---|---|---|---|",
        ]
        for name, members in groups.items():
            cells, spreads = [], []
            for key in ("natural_val", "target_val", "target_test", "real"):
                values = np.array([m[key] for m in members])
                cells.append(f"{values.mean():.3f} ± {values.std(ddof=1):.3f}")
                spreads.append((values.max() - values.min()) / values.mean())
            lines.append(
                f"| `{name}` | {len(members)} | "
                + " | ".join(cells)
                + f" | {100 * max(spreads):.1f} % |"
            )
        lines.append("")
    gray = [r for r in rows if r["kind"] == "intensity"]
    if gray:
        lines += [
            "### Intensity-intensity nets",
            "",
            "Validation columns choose, as for the event models: `natural-val` is the same 64 "
            "natural pairs with the right image instead of events; `target-val` and "
            "`target-test` the synthetic scenes' gray pairs; `real` the mean over the real "
            "intensity pairs below, read once, choosing nothing.",
            "",
            "| net | natural-val | target-val | val score | target-test | real |",
            "|---|---|---|---|---|---|",
        ]
        for r in gray:
            real = np.mean([p["net"] for p in r["real_pairs"]]) if r["real_pairs"] else None
            lines.append(
                f"| `{r['model']}` | {fmt(r['natural_val'])} | {fmt(r['target_val'])} | "
                f"{fmt(r.get('val_score'))} | {fmt(r['target_test'])} | {fmt(real)} |"
            )
        lines += ["", *pick_lines(rows, result.get("picked_intensity"), "intensity")]
        lines += [
            "### Intensity-intensity nets on the real intensity pairs",
            "",
            "The stereo backbone alone: both views real images, no events. SGBM's figure is "
            "over the pixels it matched (its coverage in brackets); the net and the constant "
            "are dense.",
            "",
            "| net | real pair | net | SGBM (coverage) | constant | net / SGBM |",
            "|---|---|---|---|---|---|",
        ]
        for r in gray:
            for p in r["real_pairs"]:
                lines.append(
                    f"| `{r['model']}` | {p['pair']} | {fmt(p['net'])} | {fmt(p['sgbm'])} "
                    f"({100 * p['sgbm_coverage']:.0f} %) | {fmt(p['constant'])} | "
                    f"{p['net'] / p['sgbm']:.2f} |"
                )
            lines.append(
                f"| `{r['model']}` | synthetic target-val / target-test (gray pair) | "
                f"{fmt(r['target_val'])} / {fmt(r['target_test'])} | | | |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="the Middlebury scene folders")
    parser.add_argument("--data-root", type=Path, default=ROOT / "data")
    parser.add_argument("--runs", nargs="*", default=[], help="candidate run folders")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    parser.add_argument(
        "--reuse",
        action="store_true",
        help="keep the rows of the last transfer.json whose weights are unchanged (same "
        "sha256; never a +guided row); the evaluation itself is assumed unchanged since",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    natural = natural_val()
    earlier = previous_rows(args.out / "transfer.json") if args.reuse else {}
    rows = []
    for name in [*shipped_stereo_names(), *args.runs]:
        weights = resolve_weights(split_guided(name) or name)  # <model>+guided: its model's
        sha = sha256_of(weights)
        # a guided row also depends on the guidance's defaults, not on the weights alone
        if earlier.get(name, {}).get("weights_sha256") == sha and split_guided(name) is None:
            rows.append({**earlier[name], "reused": True})
        elif StereoPipeline.load(split_guided(name) or name).inputs.right == "gray":
            rows.append(gray_row(name, args.data_root, args.data))
        else:
            rows.append(event_row(name, args.data_root, args.data, natural))
        rows[-1]["weights_sha256"] = sha
        rows[-1]["mode"] = read_card(weights).get("mode", "self_supervised")
        print(json.dumps(rows[-1]))
    given = argv if argv is not None else sys.argv[1:]
    shown, skip = [], False
    for arg in given:
        shown.append("DIR" if skip else arg)
        skip = arg == "--data"
    result = {
        "rows": rows,
        "picked": pick(rows),
        "picked_intensity": pick(rows, "intensity"),
        "script": "uv run python scripts/results_transfer.py " + shlex.join(shown),
        "machine": f"Python {platform.python_version()}, {platform.machine()}",
    }
    write_text_atomic(args.out / "transfer.json", json.dumps(result, indent=2) + "\n")
    write_text_atomic(args.out / "transfer.md", page(result))
    print(
        f"picked {result['picked']} and {result['picked_intensity']}; wrote {args.out / 'transfer.md'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
