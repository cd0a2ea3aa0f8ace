"""scripts/results_transfer.py: the shipping rule reads the validation columns only, and the page
says when a pick is inside the seed spread."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def transfer(load_script):
    return load_script("results_transfer")


def row(name, natural, target, test, real):
    return {
        "model": name,
        "kind": "events",
        "natural_val": natural,
        "target_val": target,
        "target_test": test,
        "real": real,
        "real_constant": 2.5,
        "real_sgbm_voxel": 1.3,
    }


def test_the_rule_ignores_test_and_real_columns(transfer) -> None:
    rows = [
        row("default", 10.0, 3.0, 2.0, 3.0),
        row("a", 8.0, 3.3, 9.0, 9.0),  # score (0.8 + 1.1) / 2 = 0.95
        row("b", 9.0, 3.3, 0.1, 0.1),  # score (0.9 + 1.1) / 2 = 1.00: best test and real
    ]
    assert transfer.pick(rows) == "a"
    assert rows[1]["val_score"] == pytest.approx(0.95)
    assert rows[2]["val_score"] == pytest.approx(1.0)
    assert transfer.pick([row("x", 1, 1, 1, 1)]) is None, "no default to compare with"


def test_the_page_says_a_small_margin_is_not_a_finding(transfer) -> None:
    rows = [row("default", 10.0, 3.0, 2.0, 3.0), row("a", 8.0, 3.3, 9.0, 9.0)]
    result = {"rows": rows, "picked": transfer.pick(rows), "script": "s", "machine": "m"}
    text = transfer.page(result)
    assert "It picks `a`." in text
    assert "5.0 %" in text and "is not replaced" in text
    rows = [row("default", 10.0, 3.0, 2.0, 3.0), row("a", 5.0, 2.0, 9.0, 9.0)]
    result = {"rows": rows, "picked": transfer.pick(rows), "script": "s", "machine": "m"}
    assert "is not replaced" not in transfer.page(result)


def test_seeds_of_one_config_are_grouped(transfer) -> None:
    rows = [
        row("default", 10.0, 3.0, 2.0, 3.0),
        row("runs/a", 8.0, 3.3, 3.0, 2.0),
        row("runs/a-seed1", 9.0, 3.5, 3.2, 2.2),
    ]
    assert list(transfer.seed_groups(rows)) == ["runs/a"]
    result = {"rows": rows, "picked": transfer.pick(rows), "script": "s", "machine": "m"}
    text = transfer.page(result)
    assert "| `runs/a` | 2 | 8.500 ± 0.707 |" in text
    assert "11.8 %" in text  # (9 - 8) / 8.5, the largest relative spread


def gray(name, natural, target, real):
    pairs = [{"pair": "p/1x1", "net": real, "sgbm": 0.5, "sgbm_coverage": 0.9, "constant": 3.0}]
    return {
        "model": name,
        "kind": "intensity",
        "natural_val": natural,
        "target_val": target,
        "target_test": 1.0,
        "real_pairs": pairs,
    }


def test_intensity_nets_are_picked_against_pretrain_gray(transfer) -> None:
    rows = [
        row("default", 10.0, 3.0, 2.0, 3.0),
        gray("pretrain-gray", 3.0, 1.5, 0.9),
        gray("runs/long", 2.4, 1.5, 2.0),  # (0.8 + 1.0) / 2 = 0.9, worse on the real pairs
    ]
    assert transfer.pick(rows, "intensity") == "runs/long"
    assert rows[2]["val_score"] == pytest.approx(0.9)
    assert transfer.pick(rows) == "default", "the event rule ignores intensity nets"
    result = {
        "rows": rows,
        "picked": transfer.pick(rows),
        "picked_intensity": transfer.pick(rows, "intensity"),
        "script": "s",
        "machine": "m",
    }
    text = transfer.page(result)
    assert "| `runs/long` | 2.400 | 1.500 | 0.900 | 1.000 | 2.000 |" in text
    assert "It picks `runs/long`." in text and "10.0 %" in text


def test_reused_rows_are_named_and_read_back(transfer, tmp_path) -> None:
    rows = [{**row("default", 10.0, 3.0, 2.0, 3.0), "weights_sha256": "ab", "reused": True}]
    result = {"rows": rows, "picked": transfer.pick(rows), "script": "s", "machine": "m"}
    assert "Kept from an earlier run of this script" in transfer.page(result)
    assert "`default`" in transfer.page(result)
    assert transfer.previous_rows(tmp_path / "missing.json") == {}
    path = tmp_path / "transfer.json"
    path.write_text('{"rows": [{"model": "default", "weights_sha256": "ab"}]}')
    assert transfer.previous_rows(path) == {"default": {"model": "default", "weights_sha256": "ab"}}


def test_a_supervised_event_net_is_shown_but_never_picked(transfer) -> None:
    rows = [
        row("default", 10.0, 3.0, 2.0, 3.0),
        {**row("runs/upper", 4.0, 2.0, 1.0, 1.0), "mode": "supervised"},
        row("runs/ssl", 9.0, 3.0, 2.0, 2.0),
    ]
    assert transfer.pick(rows) == "runs/ssl"
    result = {"rows": rows, "picked": transfer.pick(rows), "script": "s", "machine": "m"}
    text = transfer.page(result)
    assert "| `runs/upper` (supervised: the ceiling) | 4.000 |" in text
    assert "the rule does not ship it" in text
