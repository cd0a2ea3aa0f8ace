"""Run the real-image benchmark and write docs/results/real.json and docs/results/real.md.

    uv run python scripts/results_real.py --data DIR          # the committed grid, 24 cases
    uv run python scripts/results_real.py --data DIR --full   # 48 cases
    uv run python scripts/results_real.py --data DIR --quick  # 6 cases

DIR is a folder of Middlebury scene folders (``middlebury2003-cones``, ``middlebury2003-teddy``,
``middlebury-tsukuba``). The default grid is the smaller scale of each scene x 4 motions x 2
presets (24 cases; :meth:`BenchmarkGrid.standard`), because a 2-core CPU shared with other work
needs about an hour for the full one (3 scenes x 2 scales x 4 motions x 2 presets = 48 cases,
``--full``). The ``adapted`` row (``default`` adapted on the ``pan`` events of a scene, scale
and preset, evaluated on the other motions) runs on the clean preset only (an adaptation takes
minutes on a CPU) with the defaults of ``evstereo adapt`` (at most 400 steps or 10 minutes,
batch 2, lr 1e-4, ``gd+sm``, the proxy labels of ``AdaptConfig``); ``--adapt-all`` adds the
noisy preset (the committed page is run with it). Every number in the written files comes from
this run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import shlex
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.cli.adapt import parse_agreement  # noqa: E402
from evstereo.errors import EvStereoError  # noqa: E402
from evstereo.eval.guided import (  # noqa: E402
    DEFAULT_HINT_BLOCK_PX,
    DEFAULT_HINT_UNIQUENESS,
    GUIDED_SUFFIX,
    split_guided,
)
from evstereo.eval.real_benchmark import (  # noqa: E402
    ADAPTED,
    PRETRAIN_GRAY,
    BenchmarkGrid,
    run_real_benchmark,
    summary,
)
from evstereo.eval.real_cases import DEFAULT_SCALES  # noqa: E402
from evstereo.eval.real_plots import plot_cases  # noqa: E402
from evstereo.fileio import write_text_atomic  # noqa: E402
from evstereo.stereo.guidance import DEFAULT_STRENGTH, DEFAULT_WIDTH  # noqa: E402
from evstereo.train.adapt import AdaptConfig, case_adapter  # noqa: E402

ROW_NOTES = {
    "sgbm-voxel": "SGBM, left luminance against the signed voxel sum of the last 50 ms",
    "sgbm-recon": "SGBM against the shipped FireNet reconstruction after 5 earlier windows",
    "edge-sgbm": "SGBM of the left log-gradient magnitude against the right event-count image "
    "of the last 50 ms (`evstereo.eval.edge_sgbm`), holes filled along the row",
    "constant": "the mean true disparity of the case everywhere: the floor",
    "sgbm-intensity": "SGBM on the real intensity pair (no events), holes left out: the "
    "reference; its figures are over the pixels it covered",
    PRETRAIN_GRAY: "the intensity-intensity pre-trained net (shipped `pretrain-gray`, "
    "pre-trained on natural stereo pairs drawn on the fly; `default`'s own backbone was "
    "pre-trained on the `synth-pretrain` scenes instead) on the real intensity pair, no "
    "events: how far a backbone trained on synthetic scenes transfers",
    ADAPTED: "`default` adapted by `evstereo adapt` (self-supervised, no ground truth) on the "
    "`pan` events of the same scene, scale and preset, evaluated on this motion",
}


def row_note(name: str) -> str:
    """One line on what a row is: fixed for the baselines, from the card for a stereo model."""
    guided = split_guided(name)
    if guided is not None:
        return (
            f"`{guided}` guided by the confident matches of `sgbm-voxel` (holes left out; SGBM "
            f"block {DEFAULT_HINT_BLOCK_PX}, uniqueness {DEFAULT_HINT_UNIQUENESS}) on the same "
            f"window, strength {DEFAULT_STRENGTH:g}, width {DEFAULT_WIDTH:g} "
            "(`evstereo.eval.guided`; chosen on the validation splits by "
            "`scripts/tune_guidance.py`)"
            + (
                ", after the adaptation of the `adapted` row"
                if guided == "adapted"
                else ", zero-shot"
            )
        )
    return ROW_NOTES.get(name) or model_note(name)


def model_note(name: str) -> str:
    """What a stereo model row is, read from its card: net, right input and Table 1 row."""
    from evstereo.pipeline import StereoPipeline

    try:
        pipe = StereoPipeline.load(name)
    except EvStereoError:
        return f"stereo model `{name}`, zero-shot"
    row = pipe.card.get("table1_row") or {}
    seed = (pipe.card.get("shipped") or {}).get("seed")
    origin = f", Table 1 row `{row['label']}` seed {seed}" if row.get("label") else ""
    return f"stereo model `{name}` ({pipe.describe()}{origin}), zero-shot"


def fmt(value: float, digits: int = 3) -> str:
    return (
        "—"
        if value is None or (isinstance(value, float) and math.isnan(value))
        else (f"{value:.{digits}f}")
    )


def goal_lines(rows: list[dict]) -> list[str]:
    """The issue's targets, checked case by case."""
    by_case: dict[str, dict[str, dict]] = defaultdict(dict)
    for row in rows:
        by_case[row["case"]][row["model"]] = row
    lines = []
    for model in ("default", "default" + GUIDED_SUFFIX):
        with_edge = [c for c in by_case.values() if model in c and "edge-sgbm" in c]
        if not with_edge:
            continue
        ratio_ok = sum(c[model]["epe"] <= 0.6 * c["edge-sgbm"]["epe"] for c in with_edge)
        below = sum(c[model]["epe"] < c["constant"]["epe"] for c in with_edge if "constant" in c)
        beats_edge = sum(c[model]["epe"] < c["edge-sgbm"]["epe"] for c in with_edge)
        lines += [
            f"- `{model}` at most 0.6x the EPE of `edge-sgbm`: {ratio_ok} of {len(with_edge)} "
            "cases (target: all).",
            f"- `{model}` below `edge-sgbm` at all: {beats_edge} of {len(with_edge)} cases.",
            f"- `{model}` below `constant`: {below} of {len(with_edge)} cases (target: all).",
        ]
    gray = [c for c in by_case.values() if PRETRAIN_GRAY in c and "constant" in c]
    if gray:
        pairs = {}  # one entry per real pair (scene and size): the row has no events
        for c in gray:
            row = c[PRETRAIN_GRAY]
            pairs.setdefault((row["scene"], row["case"].rsplit("/", 1)[1]), c)
        below = sum(c[PRETRAIN_GRAY]["epe"] < c["constant"]["epe"] for c in pairs.values())
        within = sum(
            c[PRETRAIN_GRAY]["epe"] <= 2 * c["sgbm-intensity"]["epe"]
            for c in pairs.values()
            if "sgbm-intensity" in c
        )
        lines += [
            f"- `{PRETRAIN_GRAY}` below `constant`: {below} of {len(pairs)} real pairs "
            "(target: all).",
            f"- `{PRETRAIN_GRAY}` at most 2x the EPE of `sgbm-intensity` (dense against SGBM on "
            f"its covered pixels): {within} of {len(pairs)} real pairs (target: all).",
        ]
    for row in (ADAPTED, ADAPTED + GUIDED_SUFFIX):
        adapted = [c for c in by_case.values() if row in c and "default" in c]
        if not adapted:
            continue
        ratios = [c[row]["epe"] / c["default"]["epe"] for c in adapted]
        ok = sum(r <= 0.8 for r in ratios)
        small = [
            c
            for c in adapted
            if c[row]["scene"] != "middlebury-tsukuba" and c[row]["case"].endswith("x160")
        ]
        small_ok = sum(c[row]["epe"] <= 1.2 for c in small)
        worse = [c[row]["case"] for c, r in zip(adapted, ratios, strict=True) if r >= 1]
        lines += [
            f"- `{row}` at most 0.8x the zero-shot `default` EPE: {ok} of {len(adapted)} cases "
            f"(ratios {min(ratios):.2f}-{max(ratios):.2f}, mean {sum(ratios) / len(ratios):.2f}).",
            f"- `{row}` below the zero-shot `default` at all: {sum(r < 1 for r in ratios)} of "
            f"{len(adapted)} cases" + (f" (worse on {', '.join(worse)})" if worse else "") + ".",
            f"- `{row}` at most 1.2 px on cones and teddy at 133x160: {small_ok} of "
            f"{len(small)} cases.",
        ]
    return lines


def proxy_phrase(adapt: dict) -> str:
    """``" plus proxy labels from ... (weight 0.3; ...)"`` for the adaptation settings of
    real.json, or ``""`` without proxy labels."""
    if adapt.get("proxy", "none") == "none":
        return ""
    checks = [f"weight {adapt['proxy_weight']:g}"]
    if adapt.get("proxy_agreement_px") is not None:
        checks.append(f"where its windows agree within {adapt['proxy_agreement_px']:g} px")
    if adapt.get("proxy_net_agreement_px") is not None:
        checks.append(
            f"within {adapt['proxy_net_agreement_px']:g} px of the zero-shot model's own prediction"
        )
    return f" plus proxy labels from `{adapt['proxy']}`'s confident matches ({'; '.join(checks)})"


def page(result: dict, script: str, figure: str | None = None) -> str:
    """The Markdown page; ``figure`` is the per-case figure's path relative to the page."""
    rows = result["rows"]
    grid = result["grid"]
    lines = [
        "## Real images",
        "",
        f"Written by `{script}` (do not edit). Real left images and real ground truth of the "
        "Middlebury stereo scenes (Scharstein and Szeliski: cones and teddy of 2003, tsukuba); "
        "the right view's events are simulated by evstereo's simulator from the real right "
        "image moving along a 300 ms trajectory that ends at the rectified pose "
        f"(motions {', '.join(grid['motions'])}; presets {', '.join(grid['presets'])}). "
        "The models never saw these pairs: nothing trains or tunes on them. EPE in pixels over "
        "valid ground-truth pixels; bad-k and coverage (the share of valid ground-truth pixels "
        "a row predicted) in percent.",
        "",
        f"{len(result['cases'])} cases; scales (factor of the full size) "
        + "; ".join(f"{k}: {', '.join(f'{v:.4g}' for v in vs)}" for k, vs in grid["scales"].items())
        + f". Run time {result['seconds']:.0f} s on {result['machine']} (a loaded, shared "
        "machine: timings are rough).",
        "",
        "Rows:",
        "",
    ]
    notes = result.get("notes") or {}
    for name in result["models"]:
        lines.append(f"- `{name}`: {notes.get(name) or row_note(name)}.")
    if PRETRAIN_GRAY not in result["models"]:
        lines.append(
            f"- `{PRETRAIN_GRAY}` (the intensity-intensity pre-trained net on the real intensity "
            "pair) is not measured here: no such net was given to this run."
        )
    adapt = result.get("adaptation")
    if adapt:
        lines += [
            "",
            f"Adaptation (`adapted` rows): `{adapt['model']}`, at most {adapt['steps']} steps or "
            f"{adapt['minutes']:g} minutes each, batch {adapt['batch_size']}, lr "
            f"{adapt['lr']:g}, losses {adapt['losses']}{proxy_phrase(adapt)}, windows "
            f"{', '.join(f'{s:g}' for s in adapt['window_scales'])} x 50 ms ending at the frame; "
            f"on presets {', '.join(grid['adapt_presets'])}"
            + (
                ""
                if grid.get("adapt_scales") is None
                else " at the scales "
                + "; ".join(
                    f"{k}: {', '.join(f'{v:.4g}' for v in vs)}"
                    for k, vs in grid["adapt_scales"].items()
                )
            )
            + ". Each adaptation (source case: steps run, seconds, loss first -> last step): "
            + "; ".join(
                f"{a['source']}: {a.get('steps', '?')} steps, {a['seconds']:.0f} s"
                + (
                    f", loss {a['loss_first']:.4f} -> {a['loss_last']:.4f}"
                    if a.get("loss_first") is not None
                    else ""
                )
                for a in result["adapted"] or []
            )
            + ".",
        ]
    lines += ["", "### Summary (mean over each row's cases)", ""]
    lines += [
        "| model | cases | EPE px | bad1 % | bad3 % | coverage % |",
        "|---|---|---|---|---|---|",
    ]
    for row in summary(rows):
        lines.append(
            f"| `{row['model']}` | {row['cases']} | {fmt(row['epe'])} | {fmt(100 * row['bad1'], 1)} "
            f"| {fmt(100 * row['bad3'], 1)} | {fmt(100 * row['coverage'], 1)} |"
        )
    if any(r["model"] == ADAPTED for r in rows):
        cases = {r["case"] for r in rows if r["model"] == ADAPTED}
        same = [r for r in summary([r for r in rows if r["case"] in cases])]
        lines += ["", "On the cases with an `adapted` row only:", ""]
        lines += ["| model | cases | EPE px | bad1 % | bad3 % |", "|---|---|---|---|---|"]
        for row in same:
            lines.append(
                f"| `{row['model']}` | {row['cases']} | {fmt(row['epe'])} "
                f"| {fmt(100 * row['bad1'], 1)} | {fmt(100 * row['bad3'], 1)} |"
            )
    if figure is not None:
        lines += [
            "",
            f"![EPE of each case: default, default+guided, adapted and the floors]({figure})",
            "",
            "*Each case's EPE (px), one panel per scene and size, bars per row "
            "(`evstereo.eval.real_plots`; an `adapted` bar is missing where the case is the "
            "adaptation's own motion or preset).*",
        ]
    lines += ["", "### Targets of the issue, case by case", "", *goal_lines(rows)]
    lines += ["", "### Per case (EPE px; `sgbm-intensity` with its coverage)", ""]
    models = list(dict.fromkeys(r["model"] for r in rows))
    by_case: dict[str, dict[str, dict]] = defaultdict(dict)
    for row in rows:
        by_case[row["case"]][row["model"]] = row
    lines += [
        "| case | " + " | ".join(f"`{m}`" for m in models) + " |",
        "|---|" + "---|" * len(models),
    ]
    for case, cells in by_case.items():
        values = []
        for m in models:
            r = cells.get(m)
            if r is None:
                values.append("")
            elif r["coverage"] < 0.9995:
                values.append(f"{fmt(r['epe'])} ({100 * r['coverage']:.0f} %)")
            else:
                values.append(fmt(r["epe"]))
        lines.append(f"| {case} | " + " | ".join(values) + " |")
    return "\n".join(lines) + "\n"


def figure(args: argparse.Namespace, result: dict | None = None) -> str:
    """Draw the per-case figure of ``result`` (default: ``--out``'s real.json) into
    ``--images`` and return its path relative to the page."""
    if result is None:
        result = json.loads((args.out / "real.json").read_text())
    path = plot_cases(result["rows"], args.images / "epe_by_case.png")
    return Path(os.path.relpath(path, args.out)).as_posix()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="a folder of Middlebury scene folders (required to run)")
    parser.add_argument("--quick", action="store_true", help="6 cases instead of 24")
    parser.add_argument("--full", action="store_true", help="48 cases instead of 24")
    parser.add_argument("--adapt-all", action="store_true", help="adapt on both presets")
    parser.add_argument("--adapt-steps", type=int, default=400)
    parser.add_argument("--adapt-minutes", type=float, default=10.0)
    parser.add_argument("--adapt-lr", type=float, default=AdaptConfig.lr)
    parser.add_argument(
        "--adapt-proxy",
        default=AdaptConfig.proxy,
        help="proxy labels of the adaptation (none, sgbm-voxel, edge-sgbm; default: "
        "evstereo adapt's)",
    )
    parser.add_argument("--adapt-proxy-weight", type=float, default=AdaptConfig.proxy_weight)
    parser.add_argument(
        "--adapt-proxy-agreement-px",
        type=parse_agreement,
        default=AdaptConfig.proxy_agreement_px,
        help="pixels, or off (as evstereo adapt --proxy-agreement-px)",
    )
    parser.add_argument(
        "--adapt-proxy-net-agreement-px",
        type=parse_agreement,
        default=AdaptConfig.proxy_net_agreement_px,
        help="pixels, or off (as evstereo adapt --proxy-net-agreement-px)",
    )
    parser.add_argument("--models", default=None, help="comma-separated rows (default all)")
    parser.add_argument(
        "--pretrain",
        default=None,
        help=f"the net of the {PRETRAIN_GRAY} rows (a run folder; default the shipped one)",
    )
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    parser.add_argument(
        "--images",
        type=Path,
        default=ROOT / "docs" / "images" / "real",
        help="where the per-case figure goes (epe_by_case.png)",
    )
    parser.add_argument(
        "--page-only",
        action="store_true",
        help="rewrite real.md from the real.json of --out, running nothing (rows without a "
        "saved note get one from the model's card as it is now)",
    )
    args = parser.parse_args(argv)
    if args.page_only:
        result = json.loads((args.out / "real.json").read_text())
        write_text_atomic(args.out / "real.md", page(result, result["script"], figure(args)))
        print(f"wrote {args.out / 'real.md'} from {args.out / 'real.json'}")
        return 0
    if args.data is None:
        parser.error("--data DIR is required (or --page-only)")
    if args.quick and args.full:
        parser.error("--quick and --full exclude each other")
    grid = (
        BenchmarkGrid.quick()
        if args.quick
        else BenchmarkGrid(scales=DEFAULT_SCALES, adapt_presets=("clean",))
        if args.full
        else BenchmarkGrid.standard()
    )
    if args.adapt_all:
        grid = dataclasses.replace(grid, adapt_presets=grid.presets)
    config = AdaptConfig(
        steps=args.adapt_steps,
        minutes=args.adapt_minutes,
        lr=args.adapt_lr,
        crop=None,
        proxy=args.adapt_proxy,
        proxy_weight=args.adapt_proxy_weight,
        proxy_agreement_px=args.adapt_proxy_agreement_px,
        proxy_net_agreement_px=args.adapt_proxy_net_agreement_px,
    )
    models = None if args.models is None else [m.strip() for m in args.models.split(",")]
    result = run_real_benchmark(
        args.data,
        models=models,
        grid=grid,
        adapter=case_adapter("default", config),
        pretrain_model=args.pretrain,
    )
    given = argv if argv is not None else sys.argv[1:]
    shown, skip = [], False
    for arg in given:  # the data folder is the user's own: shown as DIR
        shown.append(
            "DIR" if skip else arg.split("=")[0] + "=DIR" if arg.startswith("--data=") else arg
        )
        skip = arg == "--data"
    script = "uv run python scripts/results_real.py " + shlex.join(shown)
    result["script"] = script.strip()
    result["notes"] = {name: row_note(name) for name in result["models"]}
    result["machine"] = f"Python {platform.python_version()}, {platform.machine()}"
    result["adaptation"] = {
        "model": "default",
        "steps": config.steps,
        "minutes": config.minutes,
        "batch_size": config.batch_size,
        "lr": config.lr,
        "losses": config.losses,
        "window_scales": list(config.window_scales),
        "proxy": config.proxy,
        "proxy_weight": config.proxy_weight,
        "proxy_agreement_px": config.proxy_agreement_px,
        "proxy_net_agreement_px": config.proxy_net_agreement_px,
    }
    write_text_atomic(args.out / "real.json", json.dumps(result, indent=2, allow_nan=True) + "\n")
    write_text_atomic(args.out / "real.md", page(result, result["script"], figure(args, result)))
    for row in summary(result["rows"]):
        print(f"{row['model']:<16} EPE {row['epe']:.3f} ({row['cases']} cases)")
    print(f"wrote {args.out / 'real.json'} and {args.out / 'real.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
