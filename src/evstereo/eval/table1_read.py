"""Reading Table 1: seed means, the paper's figures beside ours, and one sentence per row.

:func:`seed_summary` turns per-seed figures into mean and standard deviation (sample std,
``None`` with one seed). :data:`PAPER` holds the paper's Table 1 (Gu, Zhou, Chu et al., "Self-
Supervised Intensity-Event Stereo Matching", J. Imaging Sci. Technol. 2022; synthetic data,
GPU-scale nets): figures of a cell where the paper gives them, else the range it gives over a
group of rows. :func:`row_sentence` says, from the figures alone, where a measured row agrees
with the paper's order of rows and where not; :func:`goal_lines` reads the issue's goals.

Two figures are "apart" when their seed means differ by more than the sum of their standard
deviations (both with at least two seeds); otherwise the difference is within the seed spread.

Examples:
    >>> s = seed_summary([{"epe": 2.0, "bad1": 0.5, "bad3": 0.2, "bad5": 0.1},
    ...                   {"epe": 3.0, "bad1": 0.6, "bad3": 0.3, "bad5": 0.2}])
    >>> s["epe"], round(s["epe_std"], 3), s["n"]
    (2.5, 0.707, 2)
    >>> paper_figure("all*", "e2vid", "deeppruner").text
    '0.913 / 0.289 / 0.074 / 0.042'
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from evstereo.eval.table1 import PAPER_ROWS

METRICS = ("epe", "bad1", "bad3", "bad5")
ALL_STAR_OVER_UPPER = 1.15
"""Goal: all* at most this times ``upper`` (intensity-intensity, same net) for the best front end."""
ALL_STAR_OVER_SGBM = 0.5
"""Goal: all* at most this times SGBM on the same right input."""


@dataclass(frozen=True)
class PaperFigure:
    """A figure of the paper's Table 1.

    Attributes:
        epe_low, epe_high: the EPE in pixels (equal for one cell; a range over a group of rows).
        text: as the paper gives it: ``EPE / >1 / >3 / >5`` (rates as fractions) where it
            gives them, else the EPE or its range.
        note: what the paper's figure is for.
    """

    epe_low: float
    epe_high: float
    text: str
    note: str


def _cell(epe: float, note: str, bad: tuple[float, float, float] | None = None) -> PaperFigure:
    text = f"{epe:.3f}" if bad is None else " / ".join(f"{v:.3f}" for v in (epe, *bad))
    return PaperFigure(epe, epe, text, note)


def _range(low: float, high: float, note: str) -> PaperFigure:
    return PaperFigure(low, high, f"{low}-{high}", note)


PAPER: dict[tuple[str, str | None, str | None], PaperFigure] = {
    ("upper", "gray", None): _cell(
        0.712, "the paper's upper bound: DeepPruner, both views intensity", (0.123, 0.027, 0.015)
    ),
    ("baseline", None, None): _range(4.8, 10.3, "range over the paper's baselines"),
    ("gd+sm*", None, None): _range(1.32, 1.59, "range over the paper's L_gd + L_sm rows"),
    ("all", None, None): _range(1.57, 1.99, "range over the paper's shared-feature rows"),
    ("all*", "firenet", "aanet"): _cell(1.201, "the paper's FireNet + AANet"),
    ("all*", "e2vid", "aanet"): _cell(1.101, "the paper's E2VID + AANet"),
    ("all*", "firenet", "deeppruner"): _cell(0.971, "the paper's FireNet + DeepPruner"),
    ("all*", "e2vid", "deeppruner"): _cell(
        0.913, "the paper's E2VID + DeepPruner", (0.289, 0.074, 0.042)
    ),
}
"""The paper's Table 1 by ``(row, front end, net)``; ``None`` matches any. Reconstruction front
ends only (the paper has no voxel-grid rows and no upper bound on event input)."""


def paper_figure(paper_row: str, recon: str, network: str) -> PaperFigure | None:
    """The paper's figure for a cell, the most specific that applies, or ``None``."""
    if recon not in ("e2vid", "firenet") and not (paper_row == "upper" and recon == "gray"):
        return None
    for key in ((paper_row, recon, network), (paper_row, recon, None), (paper_row, None, None)):
        if key in PAPER:
            return PAPER[key]
    return None


def seed_summary(per_seed: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Mean and sample standard deviation of each of :data:`METRICS` over seeds.

    Args:
        per_seed: one mapping per seed with the metrics (EPE in pixels, rates as fractions).

    Returns:
        ``{"epe", "epe_std", "bad1", "bad1_std", ..., "n"}``; a ``*_std`` is ``None`` with
        fewer than two seeds, every figure ``None`` with none.
    """
    out: dict[str, Any] = {"n": len(per_seed)}
    for key in METRICS:
        values = [float(s[key]) for s in per_seed if s.get(key) is not None]
        mean = sum(values) / len(values) if values else None
        std = None
        if len(values) >= 2 and mean is not None:
            std = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))
        out[key], out[f"{key}_std"] = mean, std
    return out


def fmt_mean(mean: float | None, std: float | None, percent: bool = False) -> str:
    """``2.50 ± 0.71``, ``2.50`` (one seed) or ``—``; rates as percent with one decimal."""
    if mean is None:
        return "—"
    scale, digits = (100.0, 1) if percent else (1.0, 2)
    text = f"{scale * mean:.{digits}f}"
    return text if std is None else f"{text} ± {scale * std:.{digits}f}"


def compare(a: Mapping[str, Any], b: Mapping[str, Any]) -> str:
    """``"below"``, ``"above"`` (``a``'s EPE against ``b``'s, seed means apart by more than the
    sum of their standard deviations) or ``"level"`` (within the spread, or one seed)."""
    if a.get("epe") is None or b.get("epe") is None:
        return "unknown"
    if a.get("epe_std") is None or b.get("epe_std") is None:
        return "level"
    gap = float(a["epe"]) - float(b["epe"])
    if abs(gap) <= float(a["epe_std"]) + float(b["epe_std"]):
        return "level"
    return "below" if gap < 0 else "above"


def _said(relation: str, other: str) -> str:
    return {
        "below": f"clearly below {other}",
        "above": f"clearly above {other}",
        "level": f"within the seed spread of {other}",
    }[relation]


VERDICTS = ("agrees", "disagrees", "undecided", "met", "not met", "not read", "not run")
"""What a row's sentence concludes (:func:`row_reading`): against the paper's order or range
(``agrees``, ``disagrees``, ``undecided`` within the seed spread), against the issue's goal
(``met``, ``not met``), nothing to read it against (``not read``), or no figures (``not run``).
A config's ``row.why`` gives its explanation per verdict, so that an explanation written for one
outcome is never shown beside another."""


@dataclass(frozen=True)
class Reading:
    """A row read against its neighbours: the sentence and its verdict (one of
    :data:`VERDICTS`)."""

    sentence: str
    verdict: str


def _order_reading(
    row: Mapping[str, Any], other: Mapping[str, Any] | None, want: str, paper_says: str
) -> Reading:
    """Ours against ``other``, where the paper has this row ``want`` (below/above) it."""
    if other is None or other.get("epe") is None:
        missing = "no such row here" if other is None else "it is not measured"
        return Reading(
            f"The paper has this row {paper_says}; {missing}, so that order is not read here.",
            "not read",
        )
    relation = compare(row, other)
    verdict = {want: "agrees"}.get(relation, "undecided" if relation == "level" else "disagrees")
    return Reading(
        f"The paper has this row {paper_says}; ours ({fmt_mean(row['epe'], row['epe_std'])}) is "
        f"{_said(relation, other['label'] + ' (' + fmt_mean(other['epe'], other['epe_std']) + ')')}: "
        f"{verdict}.",
        verdict,
    )


def _ratio(a: Mapping[str, Any] | None, b: Mapping[str, Any] | None) -> float | None:
    if a is None or b is None or a.get("epe") is None or not b.get("epe"):
        return None
    return float(a["epe"]) / float(b["epe"])


def row_sentence(row: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> str:
    """The sentence of :func:`row_reading`."""
    return row_reading(row, rows).sentence


def row_reading(row: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> Reading:
    """One sentence on a row of the table, generated from the figures of ``rows``, and its
    verdict.

    Args:
        row: a table row (``name``, ``label``, ``recon``, ``network``, ``epe``, ``epe_std``,
            ``status``); ``name`` is a paper row, ``sgbm`` or ``edge-sgbm``.
        rows: every row of the table (the row's neighbours are looked up there).
    """
    if row.get("epe") is None:
        return Reading(
            f"Not run yet ({row.get('reason', 'no figures')}): nothing to compare.", "not run"
        )

    def find(name: str, recon: str | None = None, network: str | None = None) -> Any:
        for r in rows:
            if r["name"] == name and r["recon"] == (recon or row["recon"]):
                if r["network"] == (network or row["network"]):
                    return r
        return None

    name = row["name"]
    if name == "baseline":
        fig = PAPER[("baseline", None, None)]
        where = "inside"
        if row["epe"] < fig.epe_low:
            where = "below"
        elif row["epe"] > fig.epe_high:
            where = "above"
        verdict = "agrees" if where == "inside" else "disagrees"
        return Reading(
            f"Ours ({fmt_mean(row['epe'], row['epe_std'])}) is {where} the paper's range of "
            f"baselines ({fig.text}): {verdict}.",
            verdict,
        )
    if name == "gd+sm*":
        return _order_reading(row, find("baseline"), "below", "far below its baseline")
    if name == "all":
        return _order_reading(row, find("all*"), "above", "above all* (shared features lose)")
    if name == "all*":
        reading = _order_reading(row, find("gd+sm*"), "below", "below gd+sm*")
        fig = paper_figure("all*", row["recon"], row["network"])
        if fig is not None and fig.epe_low == fig.epe_high:
            tail = f" The paper's own figure for this cell is {fig.epe_low:.3f}."
            return Reading(reading.sentence + tail, reading.verdict)
        return reading
    if name == "upper" and row["recon"] == "gray":
        best = _best_all_star(rows, row["network"])
        if best is None:
            return Reading(
                "The bound of this net's rows; no all* row of this net is measured yet.",
                "not read",
            )
        ratio = _ratio(best, row)
        verdict = "met" if ratio is not None and ratio <= ALL_STAR_OVER_UPPER else "not met"
        return Reading(
            f"The all* of this net lowest on validation ({best['label']}) is {ratio:.2f}x this "
            f"bound (goal: at "
            f"most {ALL_STAR_OVER_UPPER}x: {verdict}; the paper's E2VID + DeepPruner is "
            f"{0.913 / 0.712:.2f}x its bound).",
            verdict,
        )
    if name == "upper":
        ratio = _ratio(find("all*"), row)
        tail = (
            "no all* on this input is measured"
            if ratio is None
            else (
                f"all* on the same input is {ratio:.2f}x it, the share of the gap that the "
                "self-supervised losses leave"
            )
        )
        return Reading(
            f"No counterpart in the paper (supervised on the {row['recon']} input); {tail}.",
            "not read",
        )
    if name in ("sgbm", "edge-sgbm"):
        candidates = [
            r
            for r in rows
            if r["name"] == "all*"
            and r.get("epe") is not None
            and (name == "edge-sgbm" or r["recon"] == row["recon"])
        ]
        if not candidates:
            return Reading(
                "No counterpart in the paper; no all* on this input is measured yet.", "not read"
            )
        best = min(candidates, key=_by_validation)
        ratio = _ratio(best, row)
        if name == "edge-sgbm":  # a floor on the raw events, no goal of its own
            return Reading(
                f"No counterpart in the paper; the all* lowest on validation ({best['label']}) is "
                f"{ratio:.2f}x it.",
                "not read",
            )
        goal = "met" if ratio is not None and ratio <= ALL_STAR_OVER_SGBM else "not met"
        return Reading(
            f"No counterpart in the paper; {best['label']} is {ratio:.2f}x this floor (goal: at "
            f"most {ALL_STAR_OVER_SGBM}x: {goal}).",
            goal,
        )
    if name == "constant":
        learned = [r for r in rows if r["name"] in PAPER_ROWS and r.get("epe") is not None]
        below = [r for r in learned if r["epe"] < row["epe"]]
        return Reading(
            f"No counterpart in the paper; the floor every learned row must beat: "
            f"{len(below)} of the {len(learned)} measured learned rows are below it.",
            "not read",
        )
    return Reading("", "not read")


def explanation(why: Mapping[str, str], verdict: str) -> str:
    """The row's explanation for ``verdict`` from its config's ``row.why``, or a note that
    none is written for this outcome (an explanation of another outcome is never shown)."""
    if verdict in ("not run", "not read") and verdict not in why:
        return ""
    if verdict in why:
        return f"Why we think so: {why[verdict]}"
    written = ", ".join(sorted(why)) or "none"
    return (
        f"(No explanation written for the verdict '{verdict}'; the config's row.why has: "
        f"{written}.)"
    )


def _by_validation(row: Mapping[str, Any]) -> float:
    """The key that picks the "best" of several rows: the validation EPE (the test figure only
    for a row without one), so that the test set chooses nothing."""
    return float(row["val_epe"] if row.get("val_epe") is not None else row["epe"])


def _best_all_star(rows: Sequence[Mapping[str, Any]], network: str) -> Mapping[str, Any] | None:
    """The all* row of ``network`` with the lowest validation EPE (see :func:`_by_validation`)."""
    measured = [r for r in rows if r["name"] == "all*" and r["network"] == network and r.get("epe")]
    return min(measured, key=_by_validation) if measured else None


def goal_lines(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The issue's goals read on the table's rows, one Markdown bullet each: all* over
    ``upper`` (intensity-intensity, same net) for the best front end, all* over SGBM on the
    same right input, and the paper's order baseline > gd+sm* > all* in the seed means."""
    lines = []
    for network in sorted({r["network"] for r in rows if r["name"] == "upper"}):
        upper = next(
            (
                r
                for r in rows
                if r["name"] == "upper" and r["recon"] == "gray" and r["network"] == network
            ),
            None,
        )
        best = _best_all_star(rows, network)
        ratio = _ratio(best, upper)
        if ratio is None:
            lines.append(f"- all* / upper ({network}): not measured yet.")
        else:
            met = "met" if ratio <= ALL_STAR_OVER_UPPER else "not met"
            lines.append(
                f"- all* / upper ({network}): {ratio:.2f} for the best front end on validation "
                f"({best['label']}; goal at most {ALL_STAR_OVER_UPPER}): {met}."
            )
    for sgbm in (r for r in rows if r["name"] == "sgbm"):
        mine = [r for r in rows if r["name"] == "all*" and r["recon"] == sgbm["recon"]]
        for r in mine:
            ratio = _ratio(r, sgbm)
            lines.append(
                f"- all* / SGBM on the {sgbm['recon']} input ({r['network']}): "
                + (
                    "not measured yet."
                    if ratio is None
                    else f"{ratio:.2f} (goal at most "
                    f"{ALL_STAR_OVER_SGBM}): {'met' if ratio <= ALL_STAR_OVER_SGBM else 'not met'}."
                )
            )
    for recon, network in sorted({(r["recon"], r["network"]) for r in rows if r["name"] == "all*"}):
        chain = [
            next(
                (
                    r
                    for r in rows
                    if r["name"] == n and r["recon"] == recon and r["network"] == network
                ),
                None,
            )
            for n in ("baseline", "gd+sm*", "all*")
        ]
        if any(r is None or r.get("epe") is None for r in chain):
            lines.append(
                f"- baseline > gd+sm* > all* ({recon}, {network}): not measured "
                "(a row is missing or not run)."
            )
            continue
        holds = chain[0]["epe"] > chain[1]["epe"] > chain[2]["epe"]
        apart = compare(chain[1], chain[0]) == "below" and compare(chain[2], chain[1]) == "below"
        lines.append(
            f"- baseline > gd+sm* > all* ({recon}, {network}): "
            + ("holds in the seed means" if holds else "does not hold in the seed means")
            + (
                ", each step beyond the seed spread."
                if apart
                else ("; not every step is beyond the seed spread." if holds else ".")
            )
        )
    return lines
