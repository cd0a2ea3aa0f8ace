"""The Markdown pages of scripts/results_table1.py: docs/results/table1.md and sweep.md, written
from its ``table1.json`` payload alone (no figure is typed here)."""

from __future__ import annotations

from typing import Any

from evstereo.eval.table1_read import fmt_mean, goal_lines

FRONT = {
    "gray": "gray frame",
    "firenet": "FireNet",
    "e2vid": "E2VID",
    "voxel": "voxel grid",
    "filter": "filter",
    "none": "none",
}
NET = {
    "aanet": "AANet",
    "deeppruner": "DeepPruner",
    "sgbm": "—",
    "edge-sgbm": "—",
    "constant": "—",
}


def _figures(r: dict[str, Any]) -> list[str]:
    if r["epe"] is None:
        return ["not run", "", "", ""]
    return [fmt_mean(r["epe"], r["epe_std"])] + [
        fmt_mean(r[k], r[f"{k}_std"], percent=True) for k in ("bad1", "bad3", "bad5")
    ]


def _seeds(r: dict[str, Any]) -> str:
    if r["network"] in ("sgbm", "edge-sgbm", "constant"):
        return "—"
    have = ", ".join(str(s) for s in r["seeds"]) or "none"
    return have if r["seeds"] == r["seeds_planned"] else f"{have} of {r['seeds_planned']}"


def _front(r: dict[str, Any]) -> str:
    if r["network"] == "edge-sgbm":
        return "events (count image)"
    return FRONT.get(r["recon"], r["recon"])


def _link(config: str) -> str:
    """A config's link from docs/results/ (a path outside the repository as it is)."""
    return config if config.startswith("/") else f"../../{config}"


def table1_page(p: dict[str, Any]) -> str:
    """docs/results/table1.md from the payload."""
    rows = p["rows"]
    waiting = [r for r in rows if r["status"] != "ok"]
    lines = [
        "## Table 1: seed means beside the paper's figures",
        "",
        f"Written by `{p['script']}` (do not edit). Figures on the test set `{p['dataset']}`, "
        "read once per run; every choice (the recipe, the shipped model) is made on the "
        f"validation set `{p['validation']}`, generated from seeds of its own. EPE in pixels "
        "and bad-pixel rates (>1, >3, >5 px, in %) over valid ground-truth pixels, each the mean "
        "± sample standard deviation over the seeds listed; seed `k` of config `<config>` is "
        f"the run folder `{p['run_layout']}`. The rows are the configs under `configs/table1/` "
        "with a `paper_row` in their `row:` block; the other configs are the sweep "
        "([sweep.md](sweep.md)). SGBM and edge-sgbm are floors on the same inputs "
        "and `constant` the floor of no input at all, the validation set's mean true disparity "
        "at every pixel (deterministic, no seeds). The paper's column is Gu et al. (2022), GPU-scale nets on "
        "their synthetic data, as the paper gives it (rates as fractions), a range where the "
        "paper gives one for a group of rows: it is the paper's, not measured here.",
        "",
    ]
    if waiting:
        lines += [
            f"**{len(waiting)} of {len(rows)} rows await training**: their run folders (or "
            "data sets) were not on the machine that wrote this page, so they read "
            '"not run"; no figure is filled in by hand. Train them with the commands of '
            "`uv run python scripts/results_table1.py --plan` and run the script again.",
            "",
        ]
    lines += [
        "| row | front end | net | EPE | >1 % | >3 % | >5 % | seeds | paper (EPE / >1 / >3 / >5) |",
        "|---|---|---|---:|---:|---:|---:|---|---|",
    ]
    for r in rows:
        paper = "—" if not r.get("paper") else f"{r['paper']['figures']} ({r['paper']['note']})"
        config = f" ([config]({_link(r['config'])}))" if r["config"] else ""
        lines.append(
            f"| {r['name']}{config} | {_front(r)} | {NET.get(r['network'], r['network'])} | "
            + " | ".join(_figures(r))
            + f" | {_seeds(r)} | {paper} |"
        )
    lines += ["", "### What each row says", ""]
    for r in rows:
        lines.append(
            f"- **{r['name']}, {_front(r)}, {NET.get(r['network'], r['network'])}** "
            f"(`{r['label']}`): {r['sentence']}" + (f" {r['why']}" if r.get("why") else "")
        )
    lines += ["", "### The issue's goals, as measured", "", *goal_lines(rows)]
    if p["missing_cells"]:
        why = ""
        if any("(voxel, " in cell for cell in p["missing_cells"]):
            why = (
                " (a baseline or shared-feature row cannot take the voxel grid: the pre-trained "
                "gray net's right branch takes one channel, the grid five)"
            )
        lines += [
            "",
            "### Cells of the paper's grid without a config",
            "",
            f"No config stands for these cells{why}: " + ", ".join(p["missing_cells"]) + ".",
        ]
    lines += ["", "### The shipped models: chosen on validation", ""]
    candidates = p.get("shipping_candidates") or {}
    if not candidates:
        lines.append(
            "No never-ground-truth row has every seed measured on the validation set "
            "yet, so none is proposed."
        )
    else:
        lines += [
            "Per shipped name, the never-ground-truth row with the lowest validation EPE "
            "(`default`: any front end; the others: their own), and that row's seed lowest on "
            "validation. Each `evstereo export` writes a card that names the validation split "
            "that chose it and holds the test figures, read once.",
            "",
            "| name | row | config | seed | validation EPE (seed / row mean) | export |",
            "|---|---|---|---:|---|---|",
        ]
        for name, c in candidates.items():
            lines.append(
                f"| `{name}` | {c['label']} | `{c['config']}` | {c['seed']} | "
                f"{c['val_epe']:.2f} / {c['row_val_epe']:.2f} | `{c['command']}` |"
            )
    return "\n".join(lines) + "\n"


def sweep_page(p: dict[str, Any]) -> str:
    """docs/results/sweep.md from the payload."""
    rows = p["sweep"]
    lines = [
        "## Appendix: the sweep",
        "",
        f"Written by `{p['script']}` (do not edit) from the `row:` blocks of the configs under "
        "`configs/table1/` that are not Table 1 rows: the stages the table's rows start from "
        "and the variants tried along the way. Figures (test set, mean ± std over the seeds "
        "measured; validation EPE beside) where their runs exist on the machine that wrote "
        'this page, else "not run". Several of these variants were first compared with the '
        "test set in view (before the validation split existed); judge them on the validation "
        "column.",
        "",
        "| row | front end | net | losses | features | starts from | test EPE | val EPE | seeds |",
        "|---|---|---|---|---|---|---:|---:|---|",
    ]
    for r in rows:
        test = "not run" if r["epe"] is None else fmt_mean(r["epe"], r["epe_std"])
        val = "" if r["val_epe"] is None else fmt_mean(r["val_epe"], r["val_epe_std"])
        lines.append(
            f"| [{r['label']}]({_link(r['config'])}) | {_front(r)} | {NET[r['network']]} | "
            f"{r['losses']} | {r['features']} | {r['parent'] or '—'} | {test} | {val} | "
            f"{_seeds(r)} |"
        )
    lines += ["", "What each row is:", ""]
    lines += [f"- **{r['label']}**: {r['about']}" for r in rows if r["about"]]
    return "\n".join(lines) + "\n"
