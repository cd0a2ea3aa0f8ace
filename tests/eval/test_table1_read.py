"""Seed means, the paper's figures and the generated sentences of Table 1."""

from __future__ import annotations

import pytest

from evstereo.eval.table1_read import (
    VERDICTS,
    compare,
    explanation,
    fmt_mean,
    goal_lines,
    paper_figure,
    row_reading,
    row_sentence,
    seed_summary,
)


def row(name, epe, std=0.1, recon="firenet", network="aanet"):
    return {
        "name": name,
        "label": f"{name} ({recon})",
        "recon": recon,
        "network": network,
        "epe": epe,
        "epe_std": std,
        "status": "ok" if epe is not None else "not run",
    }


def test_seed_summary_and_its_format():
    one = seed_summary([{"epe": 2.0, "bad1": 0.5, "bad3": 0.25, "bad5": 0.125}])
    assert one["epe"] == 2.0 and one["epe_std"] is None and one["n"] == 1
    assert fmt_mean(one["epe"], one["epe_std"]) == "2.00"
    assert fmt_mean(one["bad3"], None, percent=True) == "25.0"
    two = seed_summary([{"epe": 1.0}, {"epe": 3.0}])
    assert two["epe"] == 2.0 and two["epe_std"] == pytest.approx(2**0.5)
    assert two["bad1"] is None
    assert fmt_mean(2.0, 2**0.5) == "2.00 ± 1.41" and fmt_mean(None, None) == "—"


def test_compare_needs_means_apart_by_more_than_the_spreads():
    assert compare(row("a", 1.0), row("b", 2.0)) == "below"
    assert compare(row("a", 2.0), row("b", 1.0)) == "above"
    assert compare(row("a", 1.0, 0.6), row("b", 2.0, 0.6)) == "level"
    assert compare(row("a", 1.0, None), row("b", 5.0)) == "level"  # one seed: not judged


def test_paper_figures_by_cell():
    assert paper_figure("all*", "firenet", "aanet").epe_low == 1.201
    assert paper_figure("gd+sm*", "e2vid", "deeppruner").text == "1.32-1.59"
    assert paper_figure("all*", "voxel", "aanet") is None  # the paper has no voxel rows
    assert paper_figure("upper", "firenet", "aanet") is None  # nor a bound on event input
    assert paper_figure("upper", "gray", "aanet").text.startswith("0.712 / 0.123")


@pytest.mark.parametrize(
    ("warm", "verdict"), [(5.0, "disagrees"), (3.0, "agrees"), (3.95, "undecided")]
)
def test_gd_sm_sentence_reads_the_order_against_the_baseline(warm, verdict):
    rows = [row("baseline", 4.0), row("gd+sm*", warm)]
    sentence = row_sentence(rows[1], rows)
    assert sentence.startswith("The paper has this row far below its baseline")
    assert sentence.endswith(f"{verdict}.")


def test_sentences_of_the_other_rows():
    rows = [
        row("baseline", 6.0),
        row("gd+sm*", 4.0),
        row("all", 2.0),
        row("all*", 3.0),
        row("upper", 1.0, recon="gray"),
        row("sgbm", 7.0, None),
        row("gd+sm*", None, recon="e2vid"),
    ]
    assert "inside the paper's range of baselines (4.8-10.3)" in row_sentence(rows[0], rows)
    star = row_sentence(rows[3], rows)
    assert star.endswith("The paper's own figure for this cell is 1.201.") and "agrees" in star
    assert "disagrees" in row_sentence(rows[2], rows)  # shared features below all*
    assert "3.00x this bound" in row_sentence(rows[4], rows)
    assert "0.43x this floor (goal: at most 0.5x: met)" in row_sentence(rows[5], rows)
    assert row_sentence(rows[6], rows).startswith("Not run yet")


def test_goal_lines():
    rows = [
        row("baseline", 6.0),
        row("gd+sm*", 4.0),
        row("all*", 1.1),
        row("upper", 1.0, recon="gray"),
        row("sgbm", 2.0, None),
    ]
    lines = "\n".join(goal_lines(rows))
    assert "all* / upper (aanet): 1.10 for the best front end" in lines and ": met." in lines
    assert "all* / SGBM on the firenet input (aanet): 0.55 (goal at most 0.5): not met." in lines
    assert (
        "baseline > gd+sm* > all* (firenet, aanet): holds in the seed means, each step beyond"
        in lines
    )
    rows[1] = row("gd+sm*", 7.0)
    assert "does not hold in the seed means" in "\n".join(goal_lines(rows))


def test_each_reading_carries_the_verdict_its_sentence_states():
    rows = [
        row("baseline", 12.0),
        row("gd+sm*", 4.0),
        row("all*", 3.95),
        row("upper", 1.0, recon="gray"),
        row("sgbm", 7.0, None),
        row("edge-sgbm", 5.0, None, recon="voxel", network="edge-sgbm"),
        row("all", None),
    ]
    verdicts = [row_reading(r, rows).verdict for r in rows]
    assert verdicts == [
        "disagrees",
        "agrees",
        "undecided",
        "not met",
        "not met",
        "not read",
        "not run",
    ]
    assert set(verdicts) <= set(VERDICTS)
    assert "above the paper's range" in row_reading(rows[0], rows).sentence


def test_explanation_shows_only_the_one_written_for_the_verdict():
    why = {"agrees": "the losses do what the paper says.", "disagrees": "small nets."}
    assert explanation(why, "agrees") == "Why we think so: the losses do what the paper says."
    assert explanation(why, "disagrees") == "Why we think so: small nets."
    other = explanation(why, "undecided")
    assert "No explanation written for the verdict 'undecided'" in other
    assert "agrees, disagrees" in other and "small nets" not in other
    assert explanation({}, "not run") == "" and explanation({}, "not read") == ""
    assert "No explanation written" in explanation({}, "met")


def test_the_constant_floor_counts_the_learned_rows_below_it():
    rows = [row("gd+sm*", 4.0), row("all*", 2.0), row("constant", 3.0, None, recon="none")]
    reading = row_reading(rows[2], rows)
    assert "1 of the 2 measured learned rows are below it" in reading.sentence
    assert reading.verdict == "not read"


def test_the_best_front_end_is_the_one_lowest_on_validation():
    low_test = {**row("all*", 1.0, recon="firenet"), "val_epe": 3.0}
    low_val = {**row("all*", 2.0, recon="voxel"), "val_epe": 1.0}
    upper = row("upper", 1.0, recon="gray")
    rows = [low_test, low_val, upper]
    assert "(all* (voxel)) is 2.00x this bound" in row_reading(upper, rows).sentence
    assert "2.00 for the best front end on validation (all* (voxel)" in "\n".join(goal_lines(rows))
