"""scripts/results_real.py: each row's line on the page names what the row is."""

from __future__ import annotations

import json

from evstereo.pipeline import StereoPipeline


def test_shipped_row_note_comes_from_the_card(load_script):
    real = load_script("results_real")
    card = StereoPipeline.load("default").card
    note = real.row_note("default")
    assert note.startswith("stereo model `default` (")
    assert StereoPipeline.load("default").describe() in note
    assert f"`{card['table1_row']['label']}` seed {card['shipped']['seed']}" in note


def test_baseline_and_unknown_row_notes(load_script):
    real = load_script("results_real")
    assert real.row_note("constant") == real.ROW_NOTES["constant"]
    assert real.row_note("no-such-model") == "stereo model `no-such-model`, zero-shot"


def test_page_uses_the_notes_saved_with_the_run(load_script, tmp_path):
    real = load_script("results_real")
    result = json.loads((real.ROOT / "docs" / "results" / "real.json").read_text())
    result["notes"] = {"default": "the note of the day"}
    text = real.page(result, "cmd")
    assert "- `default`: the note of the day." in text
    assert f"- `constant`: {real.ROW_NOTES['constant']}." in text


def test_page_only_rewrites_the_page_from_the_saved_run(load_script, tmp_path):
    import shutil

    import pytest

    real = load_script("results_real")
    shutil.copy(real.ROOT / "docs" / "results" / "real.json", tmp_path / "real.json")
    assert real.main(["--page-only", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "real.md").read_text()
    assert text.startswith("## Real images") and "- `constant`: " in text
    with pytest.raises(SystemExit) as info:
        real.main(["--out", str(tmp_path)])
    assert info.value.code == 2


def test_targets_name_the_cases_adaptation_made_worse(load_script):
    real = load_script("results_real")

    def row(model, case, epe):
        scene = case.split("/")[0]
        return {"model": model, "case": case, "scene": scene, "epe": epe}

    rows = [
        row("default", "a/jitter/clean/133x160", 2.0),
        row("adapted", "a/jitter/clean/133x160", 1.0),
        row("default", "middlebury-tsukuba/zoom/clean/144x192", 1.0),
        row("adapted", "middlebury-tsukuba/zoom/clean/144x192", 1.5),
    ]
    text = "\n".join(real.goal_lines(rows))
    assert "- `adapted` at most 0.8x the zero-shot `default` EPE: 1 of 2 cases" in text
    assert "(ratios 0.50-1.50, mean 1.00)" in text
    assert (
        "- `adapted` below the zero-shot `default` at all: 1 of 2 cases (worse on "
        "middlebury-tsukuba/zoom/clean/144x192)." in text
    )
    assert "- `adapted` at most 1.2 px on cones and teddy at 133x160: 1 of 1 cases." in text
