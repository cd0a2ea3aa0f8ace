"""Evaluate the Table 1 runs and write docs/results/table1.{md,json} and docs/results/sweep.md.

    uv run python scripts/results_table1.py --plan          # the training commands, in order
    uv run python scripts/results_table1.py                 # evaluate and write the tables

The rows are the configs under ``configs/table1/`` and their ``row:`` blocks
(:mod:`evstereo.eval.table1`): a config with ``paper_row`` is a row of Table 1, the others make
the sweep appendix. Seed ``k`` of config ``<stem>`` is the run folder ``<runs>/<stem>/seed<k>``
(``--plan`` prints the commands that train them, each after the run it starts from). Every seed
is evaluated on the test set (the table's figures) and on the validation set (what chooses the
shipped model, see ``evstereo export``), cached beside its weights in ``eval-test.json`` and
``eval-val.json`` (keyed by the weights' SHA-256 and the data folder; ``--refresh`` redoes
them). SGBM and edge-sgbm are evaluated on the test set with the right inputs of the paper
rows. Each figure is the mean and sample standard deviation over the seeds.

A Table 1 run that is missing (or a data set that is absent), or a sweep row that the written
tables hold figures for and whose runs are gone, is reported; the script then exits 1 and
writes nothing, unless ``--allow-missing`` (those rows become "not run").
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "scripts"))

from table1_eval import (  # noqa: E402
    classical_inputs,
    evaluate_classical,
    evaluate_constant,
    evaluate_seed,
)
from table1_pages import sweep_page, table1_page  # noqa: E402

from evstereo.errors import EvStereoError  # noqa: E402
from evstereo.eval.table1 import (  # noqa: E402
    NETWORKS,
    PAPER_ROWS,
    Table1Config,
    load_table1,
    paper_stems,
    run_dir,
    sweep_stems,
    train_command,
    train_plan,
)
from evstereo.eval.table1_read import (  # noqa: E402
    METRICS,
    explanation,
    paper_figure,
    row_reading,
    seed_summary,
)
from evstereo.fileio import atomic_paths  # noqa: E402

DEFAULTS = {
    "configs": "configs/table1",
    "runs": "runs/table1",
    "test": "data/synth-target-test",
    "val": "data/synth-target-val",
    "out": "docs/results",
}


# -- rows ------------------------------------------------------------------------------------------
def shown(path: Path) -> str:
    """``path`` relative to the repository when inside it."""
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def train_minutes(folder: Path) -> float | None:
    """Wall minutes of a run: the sum of its ``metrics.jsonl`` train lines' ``seconds``."""
    path = folder / "metrics.jsonl"
    if not path.is_file():
        return None
    lines = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line]
    seconds = [float(x["seconds"]) for x in lines if x.get("kind") == "train" and "seconds" in x]
    return round(sum(seconds) / 60.0, 2) if seconds else None


def mean_of(values: list[float | None]) -> float | None:
    """The mean of the values that are not None (None when there are none)."""
    known = [v for v in values if v is not None]
    return sum(known) / len(known) if known else None


def build_row(
    configs: dict[str, Table1Config], stem: str, args: argparse.Namespace, runs: Path
) -> dict[str, Any]:
    """One config's row: per-seed test and validation figures and their seed means."""
    config = configs[stem]
    spec = config.row
    per_seed, missing = [], []
    for seed in spec.seeds:
        test = evaluate_seed(configs, stem, seed, runs, args.test, "test", args.refresh)
        val = evaluate_seed(configs, stem, seed, runs, args.val, "val", args.refresh)
        if test["status"] != "ok" or val["status"] != "ok":
            missing.append(
                {"seed": seed, "reason": (test if test["status"] != "ok" else val)["reason"]}
            )
            continue
        per_seed.append(
            {
                "seed": seed,
                "run": test["run"],
                "weights_sha256": test["key"]["weights_sha256"],
                **{k: test[k] for k in (*METRICS, "std_ratio", "n_frames")},
                "val": {k: val[k] for k in (*METRICS, "std_ratio", "n_frames")},
                "train_minutes": train_minutes(run_dir(runs, stem, seed))
                if config.trains
                else None,
            }
        )
    commands = (
        [train_command(configs, stem, k, runs.as_posix(), ROOT) for k in spec.seeds]
        if config.trains
        else []
    )
    test_mean = seed_summary(per_seed)
    val_mean = seed_summary([s["val"] for s in per_seed])
    status = "ok" if not missing else ("partial" if per_seed else "not run")
    row: dict[str, Any] = {
        "name": spec.paper_row or spec.label,
        "label": spec.label,
        "config": shown(config.path),
        "recon": spec.recon,
        "network": spec.network,
        "features": spec.features,
        "losses": spec.losses,
        "parent": spec.parent,
        **{k: test_mean[k] for k in test_mean if k != "n"},
        "val_epe": val_mean["epe"],
        "val_epe_std": val_mean["epe_std"],
        "seeds": [s["seed"] for s in per_seed],
        "seeds_planned": list(spec.seeds),
        "status": status,
        "per_seed": per_seed,
        "missing": missing,
        "commands": commands,
        "command": commands[0] if commands else f"evaluates {spec.parent}'s weights ({spec.about})",
        "train_minutes": mean_of([s["train_minutes"] for s in per_seed]),
        "about": spec.about,
    }
    if missing:
        row["reason"] = f"{len(missing)} of {len(spec.seeds)} seeds missing: {missing[0]['reason']}"
    return row


def classical_command(name: str, spec: dict[str, Any], data: str) -> str:
    """The ``evstereo eval stereo`` command that gives the same figures."""
    parts = ["uv", "run", "evstereo", "eval", "stereo", "--model", name, "--data", data]
    if name == "sgbm":
        parts += ["--right", spec["right"]]
        if spec["recon_history"]:
            parts += ["--recon-history", str(spec["recon_history"])]
        if spec["recon_weights"]:
            parts += ["--recon-weights", spec["recon_weights"]]
    return shlex.join(parts)


def floor_row(
    name: str, label: str, recon: str, result: dict[str, Any], command: str, about: str
) -> dict[str, Any]:
    """A row of a non-learned floor (SGBM, edge-sgbm, constant): deterministic, no seeds."""
    ok = result["status"] == "ok"
    row = {
        "name": name,
        "label": label,
        "config": None,
        "recon": recon,
        "network": name,
        "features": "none",
        "losses": "none (not learned)",
        "parent": None,
        **{k: result.get(k) if ok else None for k in METRICS},
        **{f"{k}_std": None for k in METRICS},
        "val_epe": None,
        "val_epe_std": None,
        "seeds": [],
        "seeds_planned": [],
        "status": "ok" if ok else "not run",
        "per_seed": [],
        "missing": [] if ok else [{"seed": None, "reason": result["reason"]}],
        "commands": [],
        "command": command,
        "train_minutes": None,
        "about": about,
    }
    if not ok:
        row["reason"] = result["reason"]
    return row


def classical_rows(
    configs: dict[str, Table1Config], stems: list[str], args: argparse.Namespace, runs: Path
) -> list[dict[str, Any]]:
    """SGBM on each paper front end's right input, edge-sgbm and the constant floor."""
    specs = [("sgbm", s) for s in classical_inputs(configs, stems)]
    specs.append(("edge-sgbm", {"recon": "voxel"}))
    rows = []
    for name, spec in specs:
        result = evaluate_classical(name, spec, runs, args.test, args.refresh)
        history = spec.get("recon_history", 0)
        what = (
            "left log-gradient against the right event-count image"
            if name == "edge-sgbm"
            else f"right input {spec['right']}" + (f" after {history} windows" if history else "")
        )
        command = classical_command(name, spec, args.test)
        about = f"OpenCV {name}, {what}; deterministic (no seeds)"
        rows.append(floor_row(name, f"{name} ({what})", spec["recon"], result, command, about))
    rows.append(constant_row(args, runs))
    return rows


def constant_row(args: argparse.Namespace, runs: Path) -> dict[str, Any]:
    """The constant floor: the validation set's mean true disparity at every test pixel."""
    result = evaluate_constant(args.test, args.val, runs, args.refresh)
    ok = result["status"] == "ok"
    value = f"{result['value']:.2f} px" if ok else "the validation set's mean true disparity"
    about = (
        "one disparity everywhere: the validation set's mean true disparity (the test set "
        "chooses nothing); the floor every learned row must beat"
    )
    command = shlex.join(["uv", "run", "python", "scripts/results_table1.py"])
    return floor_row("constant", f"constant ({value})", "none", result, command, about)


def lost_figures(rows: list[dict[str, Any]], written: Path) -> list[str]:
    """Configs whose figures the written ``table1.json`` holds for more seeds than this pass
    measured (their runs are gone): what writing now would erase."""
    if not written.is_file():
        return []
    try:
        old = json.loads(written.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    measured = {r["config"]: set(r["seeds"]) for r in rows if r["config"]}
    lost = []
    for r in [*old.get("rows", []), *old.get("sweep", [])]:
        if r.get("config") and r.get("epe") is not None:
            if not set(r.get("seeds") or []) <= measured.get(r["config"], set()):
                lost.append(r["config"])
    return lost


SHIPPED_FRONT_ENDS = {"default": None, "firenet": "firenet", "voxel": "voxel"}
"""Each shipped stereo name and the front end its row must have (None: any)."""


def shipping_candidates(
    rows: list[dict[str, Any]], args: argparse.Namespace
) -> dict[str, dict[str, Any]]:
    """Per shipped name (:data:`SHIPPED_FRONT_ENDS`), the never-ground-truth row of its front end
    with the lowest validation EPE (seed mean, every seed measured) and that row's seed with the
    lowest validation EPE: chosen without the test figures. A name no row qualifies for is
    absent."""
    chosen = {}
    for name, front_end in SHIPPED_FRONT_ENDS.items():
        candidates = [
            r
            for r in rows
            if r["losses"] in ("gd+sm", "gd+sm+cc+itn")
            and r["status"] == "ok"
            and r["val_epe"] is not None
            and front_end in (None, r["recon"])
        ]
        if not candidates:
            continue
        best = min(candidates, key=lambda r: r["val_epe"])
        seed = min(best["per_seed"], key=lambda s: s["val"]["epe"])
        command = ["uv", "run", "evstereo", "export", seed["run"], "--as", name]
        command += ["--val", args.val, "--test", args.test]
        chosen[name] = {
            "label": best["label"],
            "config": best["config"],
            "recon": best["recon"],
            "seed": seed["seed"],
            "val_epe": seed["val"]["epe"],
            "row_val_epe": best["val_epe"],
            "command": shlex.join(command),
        }
    return chosen


# -- main ------------------------------------------------------------------------------------------
def script_command(args: argparse.Namespace) -> str:
    parts = ["uv", "run", "python", "scripts/results_table1.py"]
    for key in ("configs", "runs", "test", "val", "out"):
        if getattr(args, key) != DEFAULTS[key]:
            parts += [f"--{key}", str(getattr(args, key))]
    if args.allow_missing:
        parts.append("--allow-missing")
    return shlex.join(parts)


def missing_cells(configs: dict[str, Table1Config]) -> list[str]:
    """The cells of the paper's grid (net x front end x row) that no config stands for."""
    have = {(c.row.network, c.row.recon, c.row.paper_row) for c in configs.values()}
    cells = []
    for net in NETWORKS:
        for recon in ("firenet", "e2vid", "voxel"):
            for name in PAPER_ROWS:
                if (net, recon, name) not in have:
                    cells.append(f"{name} ({recon}, {net})")
        if (net, "gray", "upper") not in have:
            cells.append(f"upper (gray, {net})")
    return cells


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for key, default in DEFAULTS.items():
        parser.add_argument(f"--{key}", default=default, help=f"(default {default})")
    parser.add_argument("--refresh", action="store_true", help="re-evaluate cached seeds")
    parser.add_argument(
        "--allow-missing",
        action="store_true",
        help="write the tables with missing runs as 'not run' instead of failing",
    )
    parser.add_argument(
        "--plan",
        action="store_true",
        help="print the training commands of the Table 1 runs in order, and exit",
    )
    parser.add_argument("--sweep", action="store_true", help="with --plan: the sweep rows too")
    args = parser.parse_args(argv)
    try:
        configs = load_table1(
            ROOT / args.configs if not Path(args.configs).is_absolute() else args.configs
        )
    except EvStereoError as exc:
        print(f"[table1] error: {exc}", file=sys.stderr)
        return 2
    paper, sweep = paper_stems(configs), sweep_stems(configs)
    runs = Path(args.runs)
    if args.plan:
        print(
            "\n".join(
                train_plan(configs, paper + (sweep if args.sweep else []), runs.as_posix(), ROOT)
            )
        )
        return 0
    os.environ.setdefault("EVSTEREO_NO_PROGRESS", "1")
    import torch

    torch.set_num_threads(1)
    try:
        rows = [build_row(configs, s, args, runs) for s in paper]
        rows += classical_rows(configs, paper, args, runs)
        swept = [build_row(configs, s, args, runs) for s in sweep]
    except EvStereoError as exc:
        print(f"[table1] error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    json_out = out / "table1.json"
    missing = [r for r in rows if r["status"] != "ok"]
    lost = lost_figures(rows + swept, json_out)
    for r in rows:
        print(
            f"[table1] {r['label']}: {r['status']}"
            + (f" ({r['reason']})" if "reason" in r else ""),
            file=sys.stderr,
        )
    if (missing or lost) and not args.allow_missing:
        print(
            f"[table1] {len(missing)} Table 1 rows lack runs or data"
            + (
                f", and the written tables hold figures for {len(lost)} configs whose runs are "
                f"gone ({', '.join(lost[:5])})"
                if lost
                else ""
            )
            + f"; nothing written. Train them (`{shlex.join(['uv', 'run', 'python', 'scripts/results_table1.py', '--plan'])}` "
            "prints the commands) or pass --allow-missing to write them as 'not run'.",
            file=sys.stderr,
        )
        return 1
    for r in rows:
        figure = (
            paper_figure(r["name"], r["recon"], r["network"]) if r["name"] in PAPER_ROWS else None
        )
        r["paper"] = None if figure is None else {"figures": figure.text, "note": figure.note}
    whys = {shown(c.path): c.row.why for c in configs.values()}
    for r in rows:
        reading = row_reading(r, rows)
        r["sentence"], r["verdict"] = reading.sentence, reading.verdict
        r["why"] = explanation(whys[r["config"]], reading.verdict) if r["config"] else ""
    command = script_command(args)
    payload = {
        "dataset": args.test,
        "validation": args.val,
        "script": command,
        "run_layout": f"{runs.as_posix()}/<config>/seed<k>",
        "rows": rows,
        "sweep": swept,
        "missing_cells": missing_cells(configs),
        "shipping_candidates": shipping_candidates(rows + swept, args),
    }
    with atomic_paths(json_out, out / "table1.md", out / "sweep.md") as (
        tmp_json,
        tmp_md,
        tmp_sweep,
    ):
        tmp_json.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
        tmp_md.write_text(table1_page(payload), encoding="utf-8")
        tmp_sweep.write_text(sweep_page(payload), encoding="utf-8")
    print(
        f"[table1] wrote {json_out}, table1.md, sweep.md ({len(missing)} rows not run)",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
