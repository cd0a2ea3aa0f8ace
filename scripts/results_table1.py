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
import hashlib
import json
import os
import shlex
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "scripts"))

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
    weights_dir,
)
from evstereo.eval.table1_read import METRICS, paper_figure, row_sentence, seed_summary  # noqa: E402
from evstereo.fileio import atomic_paths  # noqa: E402

DEFAULTS = {
    "configs": "configs/table1",
    "runs": "runs/table1",
    "test": "data/synth-target-test",
    "val": "data/synth-target-val",
    "out": "docs/results",
}
WEIGHTS = "model.safetensors"


# -- evaluation ------------------------------------------------------------------------------------
def sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def std_ratio_recorder() -> Any:
    """An ``on_frame`` callback of :func:`evaluate_stereo` that keeps predicted and true
    disparity over valid pixels; ``ratio()`` gives pred std / gt std (the range check)."""
    import numpy as np

    pred: list[Any] = []
    gt: list[Any] = []

    def on_frame(frame: Any) -> None:
        valid = np.isfinite(frame.ground_truth) & np.isfinite(frame.disparity)
        pred.append(frame.disparity[valid].astype(np.float64))
        gt.append(frame.ground_truth[valid].astype(np.float64))

    def ratio() -> float:
        p, g = np.concatenate(pred), np.concatenate(gt)
        return float(p.std() / max(g.std(), 1e-9))

    on_frame.ratio = ratio  # type: ignore[attr-defined]
    return on_frame


def pipeline_for(config: Table1Config, folder: Path) -> Any:
    """The matcher of one seed: the run's own pipeline, or for an evaluation-only row the
    parent's weights with the row's right input."""
    from evstereo.pipeline import ModelInputs, StereoPipeline
    from evstereo.stereo.weights import load_stereo_weights, read_card

    if config.evaluate is None:
        return StereoPipeline.load(folder)
    spec = config.evaluate
    card = read_card(folder / WEIGHTS)
    inputs = ModelInputs(
        left_channels=int(card["architecture"]["left_modality"]["channels"]),
        right=spec.right_input,
        recon=spec.recon,
        recon_pretrained=True,
        recon_history=spec.recon_history,
        recon_weights=None if spec.recon_weights is None else str(ROOT / spec.recon_weights),
    )
    net = load_stereo_weights(folder / WEIGHTS)
    return StereoPipeline(net, inputs, card=card, source=str(folder))


def evaluate_seed(
    configs: dict[str, Table1Config],
    stem: str,
    seed: int,
    runs: Path,
    data: str,
    split: str,
    refresh: bool,
) -> dict[str, Any]:
    """One seed's figures on ``data`` (cached): ``{"status": "ok", "epe", ...}`` or
    ``{"status": "missing", "reason"}``."""
    from evstereo.eval.stereo_eval import evaluate_stereo

    folder = weights_dir(configs, runs, stem, seed)
    if not (folder / WEIGHTS).is_file():
        why = "unfinished" if (folder / "checkpoint.pt").is_file() else "absent"
        return {"status": "missing", "reason": f"run {folder.as_posix()} {why}"}
    if not Path(data).is_dir():
        return {"status": "missing", "reason": f"{split} set {data} absent"}
    config = configs[stem]
    key = {
        "weights_sha256": sha256(folder / WEIGHTS),
        "data_dir": str(data),
        "evaluate": None if config.evaluate is None else str(config.evaluate),
    }
    cache = run_dir(runs, stem, seed) / f"eval-{split}.json"
    if cache.is_file() and not refresh:
        cached = json.loads(cache.read_text(encoding="utf-8"))
        if cached.get("key") == key:
            return cached
    on_frame = std_ratio_recorder()
    result = evaluate_stereo(pipeline_for(config, folder), data, on_frame=on_frame)
    out = {
        "status": "ok",
        "key": key,
        "run": folder.as_posix(),
        **{k: float(result[k]) for k in METRICS},
        "n_frames": int(result["n_frames"]),
        "std_ratio": on_frame.ratio(),
    }
    with atomic_paths(cache) as (tmp,):
        tmp.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return out


def classical_inputs(configs: dict[str, Table1Config], stems: list[str]) -> list[dict[str, Any]]:
    """SGBM's right inputs: one per front end of the paper rows (e2vid, firenet, voxel), with
    the history windows and weights of that front end's ``all*`` row (else its first row)."""
    chosen: dict[str, dict[str, Any]] = {}
    for stem in sorted(stems, key=lambda s: configs[s].row.paper_row != "all*"):
        config = configs[stem]
        recon = config.row.recon
        if recon in chosen or recon not in ("e2vid", "firenet", "voxel"):
            continue
        data = dict(config.raw.get("data") or {})
        if config.evaluate is not None:
            data = {"right_input": "recon", **vars(config.evaluate)}
        history = int(data.get("recon_history") or 0)
        weights = data.get("recon_weights")
        right = "voxel" if recon == "voxel" else f"recon:{recon}"
        chosen[recon] = {
            "recon": recon,
            "right": right,
            "recon_history": history,
            "recon_weights": None if weights is None else str(weights),
        }
    return [chosen[r] for r in ("firenet", "e2vid", "voxel") if r in chosen]


def evaluate_classical(
    name: str, spec: dict[str, Any], runs: Path, data: str, refresh: bool
) -> dict[str, Any]:
    """SGBM (``spec``'s right input) or edge-sgbm on the test set, cached under
    ``<runs>/classical/``."""
    from evstereo.eval.stereo_eval import evaluate_stereo

    if not Path(data).is_dir():
        return {"status": "missing", "reason": f"test set {data} absent"}
    key = {"name": name, **spec, "data_dir": str(data)}
    slug = "-".join(
        str(v) for v in (name, spec.get("right", "events"), spec.get("recon_history", 0))
    )
    cache = runs / "classical" / (slug.replace(":", "_").replace("/", "_") + ".json")
    if cache.is_file() and not refresh:
        cached = json.loads(cache.read_text(encoding="utf-8"))
        if cached.get("key") == key:
            return cached
    options: dict[str, Any] = {}
    if name == "sgbm":
        weights = spec["recon_weights"]
        options = {
            "right": spec["right"],
            "recon_history": spec["recon_history"],
            "recon_weights": None if weights is None else str(ROOT / weights),
        }
    result = evaluate_stereo(name, data, **options)
    out = {
        "status": "ok",
        "key": key,
        **{k: float(result[k]) for k in METRICS},
        "n_frames": int(result["n_frames"]),
        "right_input": str(result["right_input"]),
    }
    cache.parent.mkdir(parents=True, exist_ok=True)
    with atomic_paths(cache) as (tmp,):
        tmp.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return out


# -- rows ------------------------------------------------------------------------------------------
def shown(path: Path) -> str:
    """``path`` relative to the repository when inside it."""
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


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
            }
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
        "commands": [train_command(configs, stem, k, runs.as_posix(), ROOT) for k in spec.seeds]
        if config.trains
        else [],
        "about": spec.about,
    }
    if missing:
        row["reason"] = f"{len(missing)} of {len(spec.seeds)} seeds missing: {missing[0]['reason']}"
    return row


def classical_rows(
    configs: dict[str, Table1Config], stems: list[str], args: argparse.Namespace, runs: Path
) -> list[dict[str, Any]]:
    """SGBM on each paper front end's right input, and edge-sgbm (deterministic: no seeds)."""
    specs = [("sgbm", s) for s in classical_inputs(configs, stems)]
    specs.append(("edge-sgbm", {"recon": "voxel"}))
    rows = []
    for name, spec in specs:
        result = evaluate_classical(name, spec, runs, args.test, args.refresh)
        ok = result["status"] == "ok"
        history = spec.get("recon_history", 0)
        what = (
            "left log-gradient against the right event-count image"
            if name == "edge-sgbm"
            else f"right input {spec['right']}" + (f" after {history} windows" if history else "")
        )
        row = {
            "name": name,
            "label": f"{name} ({what})",
            "config": None,
            "recon": spec["recon"],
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
            "about": f"OpenCV {name}, {what}; deterministic (no seeds)",
        }
        if not ok:
            row["reason"] = result["reason"]
        rows.append(row)
    return rows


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


def shipping_candidate(
    rows: list[dict[str, Any]], args: argparse.Namespace
) -> dict[str, Any] | None:
    """The never-ground-truth row with the lowest validation EPE (seed mean, every seed
    measured), and its seed with the lowest validation EPE: chosen without the test figures."""
    candidates = [
        r
        for r in rows
        if r["losses"] in ("gd+sm", "gd+sm+cc+itn")
        and r["status"] == "ok"
        and r["val_epe"] is not None
    ]
    if not candidates:
        return None
    best = min(candidates, key=lambda r: r["val_epe"])
    seed = min(best["per_seed"], key=lambda s: s["val"]["epe"])
    command = [
        "uv",
        "run",
        "evstereo",
        "export",
        seed["run"],
        "--as",
        "default",
        "--val",
        args.val,
        "--test",
        args.test,
    ]
    return {
        "label": best["label"],
        "config": best["config"],
        "seed": seed["seed"],
        "val_epe": seed["val"]["epe"],
        "row_val_epe": best["val_epe"],
        "command": shlex.join(command),
    }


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
    for r in rows:
        r["sentence"] = row_sentence(r, rows)
    command = script_command(args)
    payload = {
        "dataset": args.test,
        "validation": args.val,
        "script": command,
        "run_layout": f"{runs.as_posix()}/<config>/seed<k>",
        "rows": rows,
        "sweep": swept,
        "missing_cells": missing_cells(configs),
        "shipping_candidate": shipping_candidate(rows + swept, args),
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
