"""Choose how ``evstereo adapt`` runs, on a validation protocol that never reads a real pair.

The real-image benchmark's ``adapted`` rows adapt a model on the events of one motion and are
scored on another motion of the same scene. This script builds that protocol from natural pairs
(:mod:`evstereo.sim.natural_pairs`) instead: 128x160 pairs with disparities up to 24 px (the
range of the synthetic target scenes the shipped models trained on), drawn from a seed of their
own (``ADAPT_VAL_SEED``). Each pair's right scene moves along ``pan`` (the source: the events
adaptation sees) and along ``jitter``, ``pan-shake`` and ``zoom`` (the evaluation motions), all
through the ``clean`` preset, as in the benchmark. Every variant adapts ``default`` on the pan
events for the same number of steps and is scored on the evaluation motions' last windows
against the pair's ground truth, beside the zero-shot model and the floors (the constant at the
mean true disparity, SGBM on the voxel sum).

The variants (``VARIANTS``, in the rounds of ``ROUNDS``) change fields of
:class:`evstereo.train.adapt.AdaptConfig` from ``BASE``, the settings before this script
existed (the paper's losses alone, no proxy labels): proxy labels from ``sgbm-voxel`` or
``edge-sgbm`` (confident classical matches as sparse labels beside the self-supervised loss),
their weight, their agreement across windows and with the starting model's own prediction,
the learning rate. They are spelt out against ``BASE``, not
against ``AdaptConfig``'s defaults, which this script's choice has since moved.

The rule, fixed before the first run: the variant with the lowest mean EPE over every pair and
evaluation motion becomes the default of ``AdaptConfig`` if that mean is at most
``RULE_RATIO`` times the mean of ``none``; otherwise ``none`` stays.

Each adaptation's figures are cached under ``--cache`` (one JSON per variant and pair), so the
variants can run in separate processes (``--variants``, ``--threads 1``); every run rewrites
``docs/results/adaptation_val.{md,json}`` from what the cache holds.

    uv run python scripts/tune_adaptation.py --pairs 6 [--steps 200] [--variants none,...]
        [--held-out 6]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

ADAPT_VAL_SEED = 4_242_001
"""The natural pairs' seed: a split of its own (natural-val of results_transfer uses another)."""
HEIGHT, WIDTH, MAX_DISP_PX = 128, 160, 24.0
SOURCE_MOTION = "pan"
EVAL_MOTIONS = ("jitter", "pan-shake", "zoom")
PRESET = "clean"
DURATION_MS = 300.0
BASE: dict[str, object] = {
    "lr": 1e-4,
    "proxy": "none",
    "proxy_weight": 1.0,
    "proxy_agreement_px": None,
    "proxy_net_agreement_px": None,
}
"""The ``AdaptConfig`` fields every variant starts from (the defaults before round 1)."""
VARIANTS: dict[str, dict[str, object]] = {
    "none": {"proxy": "none"},
    "sgbm-voxel": {"proxy": "sgbm-voxel"},
    "edge-sgbm": {"proxy": "edge-sgbm"},
    "lr3e-4": {"lr": 3e-4},
    "sgbm-voxel-w0.3": {"proxy": "sgbm-voxel", "proxy_weight": 0.3},
    "sgbm-voxel-w0.3-agree1": {
        "proxy": "sgbm-voxel",
        "proxy_weight": 0.3,
        "proxy_agreement_px": 1.0,
    },
    "sgbm-voxel-w0.3-agree1-net2": {
        "proxy": "sgbm-voxel",
        "proxy_weight": 0.3,
        "proxy_agreement_px": 1.0,
        "proxy_net_agreement_px": 2.0,
    },
    "sgbm-voxel-w0.3-agree1-net3": {
        "proxy": "sgbm-voxel",
        "proxy_weight": 0.3,
        "proxy_agreement_px": 1.0,
        "proxy_net_agreement_px": 3.0,
    },
    "sgbm-voxel-w1-agree1-net2": {
        "proxy": "sgbm-voxel",
        "proxy_weight": 1.0,
        "proxy_agreement_px": 1.0,
        "proxy_net_agreement_px": 2.0,
    },
}
"""Variant name -> the fields of ``AdaptConfig`` it changes from ``BASE``."""
ROUNDS = (
    ("none", "sgbm-voxel", "edge-sgbm"),
    ("lr3e-4", "sgbm-voxel-w0.3"),
    ("sgbm-voxel-w0.3-agree1",),
    ("sgbm-voxel-w0.3-agree1-net2", "sgbm-voxel-w0.3-agree1-net3", "sgbm-voxel-w1-agree1-net2"),
)
"""The variants of each round; a later round was added after the earlier ones were seen
(round 3 also after the real benchmark had been run with round 2's pick)."""


def describe(variant: str) -> str:
    """``lr 0.0003, proxy sgbm-voxel`` style: what a variant changes."""
    fields = VARIANTS[variant]
    if fields == {"proxy": "none"}:
        return "the defaults: the paper's losses alone (gd+sm), lr 1e-4"
    return ", ".join(f"{k.replace('_', ' ')} {v:g}" if isinstance(v, float) else
                     f"{k.replace('_', ' ')} {v}" for k, v in fields.items())  # fmt: skip


RULE_RATIO = 0.95
MODEL = "default"


def build_cases(index: int):
    """The natural pair ``index`` and its events along the source and evaluation motions."""
    from evstereo.sim.moving_image import events_of_moving_image, trajectory
    from evstereo.sim.natural_pairs import NaturalPairConfig, NaturalPairs

    config = NaturalPairConfig(height=HEIGHT, width=WIDTH, max_disp_px=MAX_DISP_PX)
    pair = NaturalPairs(config, length=1000, seed=ADAPT_VAL_SEED).pair(index)
    cases = {}
    for k, motion in enumerate((SOURCE_MOTION, *EVAL_MOTIONS)):
        seed = ADAPT_VAL_SEED + 97 * index + k
        path = trajectory(motion, HEIGHT, WIDTH, duration_ms=DURATION_MS, seed=seed)
        events = events_of_moving_image(pair.right_scene, path, preset=PRESET, seed=seed)
        cases[motion] = (events, int(path.t_us[-1]) + 1)
    return pair, cases


def epe(prediction: np.ndarray, truth: np.ndarray) -> float:
    from evstereo.eval.real_benchmark import case_metrics

    return round(case_metrics(prediction, truth)["epe"], 4)


def floors(index: int) -> dict:
    """Zero-shot ``default``, the constant and SGBM on the voxel sum on each evaluation motion,
    and the proxies' coverage and EPE on the source window."""
    from evstereo.eval.sgbm_stereo import SgbmStereo
    from evstereo.pipeline import StereoPipeline
    from evstereo.train.adapt import proxy_matcher

    pair, cases = build_cases(index)
    truth = pair.disparity_left
    model = StereoPipeline.load(MODEL)
    sgbm = SgbmStereo("voxel", fill=True)
    out: dict = {"pair": index, "mean_disparity": round(float(truth.mean()), 3), "eval": {}}
    for motion in EVAL_MOTIONS:
        events, t_end = cases[motion]
        out["eval"][motion] = {
            "zero_shot": epe(model.disparity(pair.left, events, t_end_us=t_end), truth),
            "constant": epe(np.full_like(truth, truth.mean()), truth),
            "sgbm-voxel": epe(sgbm.disparity(pair.left, events, t_end_us=t_end), truth),
        }
    events, t_end = cases[SOURCE_MOTION]
    out["proxies"] = {}
    for name in ("sgbm-voxel", "edge-sgbm"):
        found = proxy_matcher(name, model.max_disp_px).disparity(pair.left, events, t_end_us=t_end)
        covered = np.isfinite(found)
        out["proxies"][name] = {
            "coverage": round(float(covered.mean()), 4),
            "epe_covered": round(float(np.abs(found - truth)[covered].mean()), 4)
            if covered.any()
            else None,
        }
    return out


def label_quality(index: int, variant: str) -> dict:
    """The proxy labels ``variant`` trains on (the pair's source events, every window), against
    the pair's ground truth: the share of pixels labelled, the labels' EPE and bad-1 there."""
    from evstereo.pipeline import StereoPipeline
    from evstereo.train.adapt import AdaptConfig, AdaptSample, training_pairs

    pair, cases = build_cases(index)
    events, t_end = cases[SOURCE_MOTION]
    config = AdaptConfig(minutes=None, **{**BASE, **VARIANTS[variant]})  # type: ignore[arg-type]
    pairs = training_pairs(
        StereoPipeline.load(MODEL), [AdaptSample(pair.left, events, t_end)],
        config.window_scales, config.proxy, config.proxy_agreement_px,
        config.proxy_net_agreement_px,
    )  # fmt: skip
    labels = np.stack([p.proxy[0, 0].cpu().numpy() for p in pairs])
    truth = np.broadcast_to(pair.disparity_left, labels.shape)
    found = np.isfinite(labels)
    error = np.abs(labels - truth)[found]
    return {
        "pair": index,
        "variant": variant,
        "coverage": round(float(found.mean()), 4),
        "epe": round(float(error.mean()), 4) if error.size else None,
        "bad1": round(float((error > 1.0).mean()), 4) if error.size else None,
    }


def adapted(index: int, variant: str, steps: int) -> dict:
    """Adapt ``MODEL`` on the pair's source events with ``variant``; EPE on each eval motion."""
    from evstereo.train.adapt import AdaptConfig, AdaptSample, adapt

    pair, cases = build_cases(index)
    events, t_end = cases[SOURCE_MOTION]
    fields = {**BASE, **VARIANTS[variant]}
    config = AdaptConfig(steps=steps, minutes=None, **fields)  # type: ignore[arg-type]
    result = adapt(MODEL, [AdaptSample(pair.left, events, t_end)], config, progress=False)
    out = {
        "pair": index,
        "variant": variant,
        "steps": result.steps,
        "seconds": round(result.seconds, 1),
        "loss_first": round(result.first_terms["total"], 4),
        "loss_last": round(result.last_terms["total"], 4),
        "eval": {},
    }
    for motion in EVAL_MOTIONS:
        events, t_end = cases[motion]
        prediction = result.pipeline.disparity(pair.left, events, t_end_us=t_end)
        out["eval"][motion] = epe(prediction, pair.disparity_left)
    return out


def cached(path: Path, make):
    """The JSON at ``path``, made by ``make()`` when missing; None when another process is
    making it (its ``.running`` marker exists)."""
    if path.is_file():
        return json.loads(path.read_text())
    from evstereo.fileio import write_text_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    marker = path.with_suffix(".running")
    try:
        marker.touch(exist_ok=False)
    except FileExistsError:
        return None
    try:
        value = make()
        write_text_atomic(path, json.dumps(value, indent=2) + "\n")
    finally:
        marker.unlink(missing_ok=True)
    return value


def choose(means: dict[str, float]) -> str:
    """The rule of the module docstring."""
    best = min(means, key=means.__getitem__)
    if best != "none" and "none" in means and means[best] <= RULE_RATIO * means["none"]:
        return best
    return "none"


def paired_difference(rows: list[dict], baseline: list[dict]) -> dict:
    """The pairs' mean EPE of ``rows`` minus that of ``baseline`` on the same pair: its mean,
    standard deviation over pairs, and how many pairs are lower."""
    base = {r["pair"]: np.mean(list(r["eval"].values())) for r in baseline}
    diffs = [float(np.mean(list(r["eval"].values())) - base[r["pair"]]) for r in rows]
    return {
        "mean": float(np.mean(diffs)),
        "std": float(np.std(diffs)),
        "lower": int(sum(d < 0 for d in diffs)),
        "pairs": len(diffs),
    }


def fmt(value) -> str:
    return "—" if value is None else f"{value:.3f}"


def page(
    floor_rows: list[dict],
    runs: dict[str, list[dict]],
    steps: int,
    command: str,
    labels: dict[str, list[dict]] | None = None,
) -> tuple:
    pairs = [f["pair"] for f in floor_rows]
    mean = lambda values: float(np.mean(values)) if values else None  # noqa: E731
    zero = mean([f["eval"][m]["zero_shot"] for f in floor_rows for m in EVAL_MOTIONS])
    const = mean([f["eval"][m]["constant"] for f in floor_rows for m in EVAL_MOTIONS])
    sgbm = mean([f["eval"][m]["sgbm-voxel"] for f in floor_rows for m in EVAL_MOTIONS])
    complete = {v: rows for v, rows in runs.items() if len(rows) == len(pairs)}
    means = {
        v: mean([r["eval"][m] for r in rows for m in EVAL_MOTIONS]) for v, rows in complete.items()
    }
    spread = {
        v: float(np.std([mean(list(r["eval"].values())) for r in rows]))
        for v, rows in complete.items()
    }
    paired = {v: paired_difference(rows, complete["none"]) for v, rows in complete.items()
              if "none" in complete}  # fmt: skip
    chosen = choose(means) if "none" in means and len(means) == len(VARIANTS) else None
    lines = [
        "## Adaptation, validated off the real pairs",
        "",
        f"Written by `{command}` (do not edit). `{MODEL}` is adapted by `evstereo.train.adapt` "
        f"(self-supervised, no ground truth read) on the `{SOURCE_MOTION}` events of a natural "
        f"pair ({HEIGHT}x{WIDTH}, disparities up to {MAX_DISP_PX:g} px, seed {ADAPT_VAL_SEED}; "
        f"the real pairs are never read here) for {steps} steps, then scored on the same pair's "
        f"{', '.join(f'`{m}`' for m in EVAL_MOTIONS)} events (preset `{PRESET}`): EPE in pixels "
        f"against the pair's ground truth. {len(pairs)} pairs; one adaptation per variant and "
        f"pair (seed 0). Run on Python {platform.python_version()}, {platform.machine()}.",
        "",
        "Variants (fields of `AdaptConfig`; a proxy adds a smooth-L1 term on the confident "
        "matches, after uniqueness, left-right and speckle checks, of that classical matcher on "
        "the source window, weight 1 unless named):",
        "",
        *[
            f"- round {k + 1}: " + "; ".join(f"`{v}` ({describe(v)})" for v in names)
            for k, names in enumerate(ROUNDS)
        ],
        "",
        "Each later round was chosen after the earlier ones had been seen, so the best row is "
        f"one of {len(VARIANTS)} tries on one validation set; the margin of the rule is there "
        "for that. Round 3 (labels kept only where the matcher's results on all five windows "
        "of the frame agree within 1 px) was also added after the real-image benchmark had "
        "been run with round 2's pick, which made the tsukuba cases worse: those real figures "
        "are no longer untouched by the choice, though the rule reads only this page. Round 4 "
        "(labels kept only where they also lie within 2 or 3 px of the zero-shot model's own "
        "prediction for the window: two independent estimates that agree) was added after the "
        "real benchmark had been run with round 3's pick, which still made the clean tsukuba "
        "cases worse.",
        "",
        f"Rule, fixed before the first run: the lowest mean wins if it is at most {RULE_RATIO}x "
        "the mean of `none`; otherwise `none` stays.",
        "",
        "### Mean over pairs and evaluation motions",
        "",
        "`spread`: the standard deviation of the pairs' means (how much the scenes differ). "
        "`minus none`: the mean over pairs of the pair's mean minus that of `none` on the same "
        "pair, ± its standard deviation over pairs, and the pairs where the variant is lower.",
        "",
        "| row | EPE px | spread over pairs | minus `none` px | pairs lower than `none` |",
        "|---|---|---|---|---|",
        f"| `{MODEL}` zero-shot | {fmt(zero)} | | | |",
        f"| `constant` (floor) | {fmt(const)} | | | |",
        f"| `sgbm-voxel` (floor) | {fmt(sgbm)} | | | |",
    ]
    for variant in VARIANTS:
        if variant in means:
            diff = paired.get(variant)
            cells = (
                " | |"
                if diff is None or variant == "none"
                else f" {diff['mean']:+.3f} ± {diff['std']:.3f} | {diff['lower']} of "
                f"{diff['pairs']} |"
            )
            lines.append(
                f"| adapted, `{variant}` | {fmt(means[variant])} | {fmt(spread[variant])} |" + cells
            )
        else:
            lines.append(
                f"| adapted, `{variant}` | not run ({len(runs.get(variant, []))} of {len(pairs)} "
                "pairs) | | | |"
            )
    lines += [""]
    if chosen is not None:
        ratio = means[min(means, key=means.__getitem__)] / means["none"]
        lines.append(
            f"The rule picks **`{chosen}`** (the lowest mean is {ratio:.3f}x that of `none`)."
        )
        diff = paired.get(chosen)
        if diff is not None and chosen != "none" and abs(diff["mean"]) < diff["std"]:
            lines.append(
                "Its difference to `none` is smaller than that difference's spread over pairs: "
                "a weak preference, which the rule fixed in advance decides."
            )
    else:
        lines.append("Not every variant has run on every pair: the rule is not applied yet.")
    lines += [
        "",
        "### Per pair",
        "",
        "| pair | motion | mean true disparity | zero-shot | constant | sgbm-voxel | "
        + " | ".join(f"`{v}`" for v in VARIANTS)
        + " |",
        "|---|---|---|---|---|---|" + "---|" * len(VARIANTS),
    ]
    by = {v: {r["pair"]: r for r in rows} for v, rows in runs.items()}
    for f in floor_rows:
        for m in EVAL_MOTIONS:
            e = f["eval"][m]
            cells = [fmt(by.get(v, {}).get(f["pair"], {}).get("eval", {}).get(m)) for v in VARIANTS]
            lines.append(
                f"| {f['pair']} | {m} | {f['mean_disparity']:.2f} | {fmt(e['zero_shot'])} | "
                f"{fmt(e['constant'])} | {fmt(e['sgbm-voxel'])} | " + " | ".join(cells) + " |"
            )
    lines += [
        "",
        "### The proxies on the source window",
        "",
        "| pair | `sgbm-voxel` coverage % | its EPE on covered px | `edge-sgbm` coverage % | its EPE |",
        "|---|---|---|---|---|",
    ]
    for f in floor_rows:
        s, e = f["proxies"]["sgbm-voxel"], f["proxies"]["edge-sgbm"]
        lines.append(
            f"| {f['pair']} | {100 * s['coverage']:.1f} | {fmt(s['epe_covered'])} | "
            f"{100 * e['coverage']:.1f} | {fmt(e['epe_covered'])} |"
        )
    labels = labels or {}
    lines += [
        "",
        "### The labels each variant trains on",
        "",
        "Every window of the source events, as `evstereo adapt` builds them (after the window "
        "and net agreement checks), against the pair's ground truth: the share of pixels "
        "labelled, the labels' EPE and bad-1 over the labelled pixels (means over pairs), and "
        "the labels' EPE on each pair.",
        "",
        "| variant | labelled % | label EPE px | label bad1 % | label EPE per pair |",
        "|---|---|---|---|---|",
    ]
    for variant, rows in labels.items():
        if len(rows) != len(pairs):
            continue
        epes = [r["epe"] for r in rows]
        known = [e for e in epes if e is not None]
        bad = [r["bad1"] for r in rows if r["bad1"] is not None]
        lines.append(
            f"| `{variant}` | {100 * float(np.mean([r['coverage'] for r in rows])):.1f} | "
            f"{fmt(mean(known))} | {100 * float(np.mean(bad)) if bad else float('nan'):.1f} | "
            + ", ".join(fmt(e) for e in epes)
            + " |"
        )
    lines += [
        "",
        "### Adaptation runs",
        "",
        "| variant | pair | steps | seconds | loss first -> last |",
        "|---|---|---|---|---|",
    ]
    for variant, rows in runs.items():
        for r in rows:
            lines.append(
                f"| `{variant}` | {r['pair']} | {r['steps']} | {r['seconds']:.0f} | "
                f"{r['loss_first']:.4f} -> {r['loss_last']:.4f} |"
            )
    result = {
        "command": command,
        "model": MODEL,
        "steps": steps,
        "pairs": pairs,
        "means": means,
        "minus_none": paired,
        "zero_shot": zero,
        "constant": const,
        "sgbm_voxel": sgbm,
        "chosen": chosen,
        "floors": floor_rows,
        "labels": labels,
        "runs": runs,
    }
    return "\n".join(lines) + "\n", result


def run_pairs(cache: Path, pairs, variants: list[str], steps: int, t0: float) -> None:
    """Make (or find in ``cache``) the floors of each pair and each variant's adaptation."""
    for i in pairs:
        cached(cache / f"floors-pair{i}.json", lambda i=i: floors(i))
        for variant in variants:
            row = cached(
                cache / f"{variant}-pair{i}.json",
                lambda i=i, variant=variant: adapted(i, variant, steps),
            )
            if row is not None:
                print(f"{variant} pair {i}: {row['eval']} ({time.perf_counter() - t0:.0f} s)")


def read_rows(cache: Path, stem: str, pairs) -> list[dict]:
    """The cached ``<stem>-pair<i>.json`` of ``pairs`` that exist, in pair order."""
    return [
        json.loads(p.read_text()) for i in pairs if (p := cache / f"{stem}-pair{i}.json").is_file()
    ]


def held_out_section(floor_rows: list[dict], runs: dict[str, list[dict]], count: int) -> tuple:
    """The page's section on the held-out pairs (``--held-out``) and its JSON: the zero-shot
    model, the floors, ``none`` and the pick, with the pick's paired difference to ``none``."""
    if len(floor_rows) < count or any(len(rows) < count for rows in runs.values()):
        done = f"{len(floor_rows)} of {count} pairs"
        return f"\n### Held out from the choice\n\nNot complete yet ({done}).\n", None
    mean = lambda values: float(np.mean(values))  # noqa: E731
    figures = {
        "zero_shot": mean([f["eval"][m]["zero_shot"] for f in floor_rows for m in EVAL_MOTIONS]),
        "constant": mean([f["eval"][m]["constant"] for f in floor_rows for m in EVAL_MOTIONS]),
        "sgbm-voxel": mean([f["eval"][m]["sgbm-voxel"] for f in floor_rows for m in EVAL_MOTIONS]),
    }
    for variant, rows in runs.items():
        figures[variant] = mean([r["eval"][m] for r in rows for m in EVAL_MOTIONS])
    pick = next((v for v in runs if v != "none"), None)
    diff = paired_difference(runs[pick], runs["none"]) if pick else None
    lines = [
        "",
        "### Held out from the choice",
        "",
        f"Pairs {floor_rows[0]['pair']}-{floor_rows[-1]['pair']} of the same seed, which no round "
        "has seen and the rule does not read: `none` and the rule's pick only, a check of the "
        "pick on new scenes.",
        "",
        "| row | EPE px |",
        "|---|---|",
        f"| `{MODEL}` zero-shot | {fmt(figures['zero_shot'])} |",
        f"| `constant` (floor) | {fmt(figures['constant'])} |",
        f"| `sgbm-voxel` (floor) | {fmt(figures['sgbm-voxel'])} |",
        *[f"| adapted, `{v}` | {fmt(figures[v])} |" for v in runs],
        "",
    ]
    if diff is not None:
        lines.append(
            f"`{pick}` minus `none`, pair by pair: {diff['mean']:+.3f} ± {diff['std']:.3f} px, "
            f"lower on {diff['lower']} of {diff['pairs']} pairs."
        )
    return "\n".join(lines) + "\n", {"pairs": [f["pair"] for f in floor_rows],
                                     "means": figures, "pick_minus_none": diff}  # fmt: skip


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument(
        "--held-out",
        type=int,
        default=0,
        help="K more pairs, after the choice's: `none` and the rule's pick only, never read by "
        "the rule (a check of the pick on pairs no round has seen)",
    )
    parser.add_argument(
        "--reverse", action="store_true", help="Take the pairs last to first (a second process)."
    )
    parser.add_argument("--cache", type=Path, default=ROOT / "runs" / "adapt-val")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args(argv)

    import torch

    from evstereo.fileio import write_result_files

    if args.threads:
        torch.set_num_threads(args.threads)
    variants = [v for v in args.variants.split(",") if v]
    unknown = set(variants) - set(VARIANTS)
    if unknown:
        parser.error(f"unknown variants {sorted(unknown)}; known: {list(VARIANTS)}")
    cache = args.cache / f"steps{args.steps}"
    t0 = time.perf_counter()
    pairs = range(args.pairs)
    run_pairs(cache, reversed(pairs) if args.reverse else pairs, variants, args.steps, t0)
    floor_rows = read_rows(cache, "floors", pairs)
    runs = {v: read_rows(cache, v, pairs) for v in VARIANTS}
    proxied = [v for v in VARIANTS if {**BASE, **VARIANTS[v]}["proxy"] != "none"]
    labels: dict[str, list[dict]] = {v: [] for v in proxied}
    for v in proxied:
        for i in pairs:
            row = cached(cache / f"labels-{v}-pair{i}.json", lambda i=i, v=v: label_quality(i, v))
            if row is not None:
                labels[v].append(row)
    command = f"uv run python scripts/tune_adaptation.py --pairs {args.pairs} --steps {args.steps}"
    if args.held_out:
        command += f" --held-out {args.held_out}"
    markdown, result = page(floor_rows, runs, args.steps, command, labels)
    if args.held_out and result["chosen"] is not None:
        held = range(args.pairs, args.pairs + args.held_out)
        compared = ["none"] + ([result["chosen"]] if result["chosen"] != "none" else [])
        run_pairs(cache, reversed(held) if args.reverse else held, compared, args.steps, t0)
        extra, result["held_out"] = held_out_section(
            read_rows(cache, "floors", held), {v: read_rows(cache, v, held) for v in compared},
            len(held),
        )  # fmt: skip
        markdown += extra
    print(write_result_files(args.out_dir, "adaptation_val", result, markdown))
    print(markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
