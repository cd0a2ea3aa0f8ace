"""scripts/tune_adaptation.py: its rule, its cache and its page."""

from __future__ import annotations

import json

import pytest


def test_rounds_name_every_variant_once(load_script):
    tune = load_script("tune_adaptation")
    names = [v for round_ in tune.ROUNDS for v in round_]
    assert sorted(names) == sorted(tune.VARIANTS) and len(names) == len(set(names))
    assert tune.describe("lr3e-4") == "lr 0.0003"
    assert tune.describe("sgbm-voxel-w0.3") == "proxy sgbm-voxel, proxy weight 0.3"


def test_rule_needs_the_margin(load_script):
    tune = load_script("tune_adaptation")
    assert tune.choose({"none": 2.0, "sgbm-voxel": 1.89, "edge-sgbm": 2.5}) == "sgbm-voxel"
    assert tune.choose({"none": 2.0, "sgbm-voxel": 1.91, "edge-sgbm": 2.5}) == "none"  # > 0.95x
    assert tune.choose({"none": 2.0, "sgbm-voxel": 2.2, "edge-sgbm": 2.5}) == "none"


def test_cache_makes_once_and_skips_a_running_entry(load_script, tmp_path):
    tune = load_script("tune_adaptation")
    calls = []
    path = tmp_path / "x.json"
    assert tune.cached(path, lambda: calls.append(1) or {"a": 1}) == {"a": 1}
    assert tune.cached(path, lambda: calls.append(1) or {"a": 2}) == {"a": 1}
    assert calls == [1] and json.loads(path.read_text()) == {"a": 1}
    assert not path.with_suffix(".running").exists()
    other = tmp_path / "y.json"
    other.with_suffix(".running").touch()  # another process is making it
    assert tune.cached(other, lambda: {"b": 1}) is None and not other.exists()


def _floor(pair):
    return {
        "pair": pair,
        "mean_disparity": 8.0,
        "eval": {
            m: {"zero_shot": 3.0, "constant": 4.0, "sgbm-voxel": 2.5}
            for m in ("jitter", "pan-shake", "zoom")
        },  # fmt: skip
        "proxies": {
            "sgbm-voxel": {"coverage": 0.6, "epe_covered": 1.2},
            "edge-sgbm": {"coverage": 0.7, "epe_covered": None},
        },  # fmt: skip
    }


def _run(variant, pair, epe):
    return {"pair": pair, "variant": variant, "steps": 5, "seconds": 1.0, "loss_first": 1.0,
            "loss_last": 0.5, "eval": {"jitter": epe, "pan-shake": epe, "zoom": epe}}  # fmt: skip


def test_page_applies_the_rule_only_when_complete(load_script):
    tune = load_script("tune_adaptation")
    floors = [_floor(0), _floor(1)]
    runs = {"none": [_run("none", 0, 2.0), _run("none", 1, 2.0)],
            "sgbm-voxel": [_run("sgbm-voxel", 0, 1.0), _run("sgbm-voxel", 1, 1.4)],
            "edge-sgbm": [_run("edge-sgbm", 0, 3.0)]}  # fmt: skip
    text, result = tune.page(floors, runs, 5, "cmd")
    assert result["chosen"] is None and "not applied yet" in text
    assert "| adapted, `edge-sgbm` | not run (1 of 2 pairs) | |" in text
    runs["edge-sgbm"].append(_run("edge-sgbm", 1, 3.0))
    text, result = tune.page(floors, runs, 5, "cmd")
    assert result["chosen"] is None  # the later rounds have not run
    for variant in [v for round_ in tune.ROUNDS[1:] for v in round_]:
        runs[variant] = [_run(variant, 0, 2.5), _run(variant, 1, 2.5)]
    text, result = tune.page(floors, runs, 5, "cmd")
    assert result["chosen"] == "sgbm-voxel"
    assert result["means"]["sgbm-voxel"] == pytest.approx(1.2)
    assert "| adapted, `sgbm-voxel` | 1.200 | 0.200 | -0.800 ± 0.200 | 2 of 2 |" in text
    assert "weak preference" not in text  # -0.8 against a spread of 0.2: clear
    assert "| `constant` (floor) | 4.000 | |" in text
    assert "The rule picks **`sgbm-voxel`** (the lowest mean is 0.600x" in text
    assert "| 1 | 60.0 | 1.200 | 70.0 | — |" in text


def test_page_shows_each_variants_labels_once_complete(load_script):
    tune = load_script("tune_adaptation")
    floors = [_floor(0), _floor(1)]
    runs = {"none": [_run("none", 0, 2.0), _run("none", 1, 2.0)]}
    label = lambda pair, epe: {"pair": pair, "coverage": 0.25, "epe": epe, "bad1": 0.1}  # noqa: E731
    labels = {"sgbm-voxel": [label(0, 1.0), label(1, 3.0)], "edge-sgbm": [label(0, None)]}
    text, result = tune.page(floors, runs, 5, "cmd", labels)
    assert "| `sgbm-voxel` | 25.0 | 2.000 | 10.0 | 1.000, 3.000 |" in text
    assert "| `edge-sgbm` | 25.0" not in text  # one pair of two: left out
    assert result["labels"] == labels


def test_label_quality_scores_the_labels_adapt_builds(load_script, monkeypatch):
    import numpy as np
    import torch

    from evstereo.train import adapt

    tune = load_script("tune_adaptation")
    truth = np.full((2, 3), 4.0, np.float32)
    pair = type("Pair", (), {"left": np.zeros((2, 3, 3)), "disparity_left": truth})()
    monkeypatch.setattr(tune, "build_cases", lambda index: (pair, {"pan": (None, 10)}))
    monkeypatch.setattr("evstereo.pipeline.StereoPipeline.load", lambda name: None)
    seen = {}

    def fake_pairs(pipe, samples, scales, proxy, agreement, net_agreement):
        seen.update(proxy=proxy, agreement=agreement, net_agreement=net_agreement)
        nan = float("nan")
        window = torch.tensor([[[[4.5, 7.0, nan], [nan, nan, nan]]]])
        return [adapt.TrainingPair(None, None, window)] * 2

    monkeypatch.setattr(adapt, "training_pairs", fake_pairs)
    row = tune.label_quality(3, "sgbm-voxel-w0.3-agree1-net2")
    assert seen == {"proxy": "sgbm-voxel", "agreement": 1.0, "net_agreement": 2.0}
    assert row["pair"] == 3 and row["coverage"] == pytest.approx(2 / 6, abs=1e-4)
    assert row["epe"] == pytest.approx(1.75) and row["bad1"] == pytest.approx(0.5)


def test_held_out_section_compares_the_pick_with_none_pair_by_pair(load_script):
    tune = load_script("tune_adaptation")
    floors = [_floor(6), _floor(7)]
    runs = {"none": [_run("none", 6, 2.0), _run("none", 7, 2.0)],
            "sgbm-voxel": [_run("sgbm-voxel", 6, 1.5), _run("sgbm-voxel", 7, 2.5)]}  # fmt: skip
    text, figures = tune.held_out_section(floors, runs, 2)
    assert "Pairs 6-7 of the same seed" in text
    assert "| adapted, `sgbm-voxel` | 2.000 |" in text and "| `constant` (floor) | 4.000 |" in text
    assert "`sgbm-voxel` minus `none`, pair by pair: +0.000 ± 0.500 px, lower on 1 of 2" in text
    assert figures["pairs"] == [6, 7] and figures["pick_minus_none"]["lower"] == 1
    text, figures = tune.held_out_section(floors[:1], {"none": runs["none"][:1]}, 2)
    assert "Not complete yet (1 of 2 pairs)" in text and figures is None
