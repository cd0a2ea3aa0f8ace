"""Every Table 1 row of ``scripts/results_table1.py`` has a config that loads strictly, and
its chain of ``init_from`` runs is one the script can order (each run after its source)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
import yaml

from evstereo.config import load_config
from evstereo.train import TrainConfig

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def table1():
    spec = importlib.util.spec_from_file_location(
        "results_table1", ROOT / "scripts" / "results_table1.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("results_table1", module)
    spec.loader.exec_module(module)
    return module


def test_row_stems_and_names_are_unique(table1):
    stems = [row.stem for row in table1.ROWS]
    names = [row.name for row in table1.ROWS]
    assert len(set(stems)) == len(stems)
    assert len(set(names)) == len(names)


def test_every_trained_row_has_a_config_that_loads(table1):
    for row in table1.ROWS:
        path = table1.CONFIG_DIR / f"{row.stem}.yaml"
        if row.kind == "baseline":
            spec = yaml.safe_load(path.read_text(encoding="utf-8"))
            assert spec["row"] == row.stem and spec["right_input"] == "recon", path
            continue
        config = load_config(TrainConfig, path)
        assert config.name == f"table1-{row.stem}", path
        if "supervised (ground truth" in row.losses:
            assert config.mode == "supervised", path
        else:
            assert config.mode == "self_supervised", path
        assert (config.data.right_input == "recon") == row.recon.startswith(
            ("firenet", "e2vid", "filter")
        ), path
        if config.data.right_input == "recon":
            assert config.data.recon == row.recon, path


def test_train_order_puts_every_run_after_its_source(table1):
    order = table1.train_order()
    trained = {row.stem for row in table1.ROWS if row.kind == "train"}
    assert set(order) == trained and len(order) == len(trained)
    position = {stem: k for k, stem in enumerate(order)}
    for stem in order:
        spec = yaml.safe_load((table1.CONFIG_DIR / f"{stem}.yaml").read_text(encoding="utf-8"))
        source = (spec.get("init_from") or {}).get("path")
        parent = Path(source).parent.name if source else None
        if parent in position:
            assert position[parent] < position[stem], (parent, stem)


def test_a_pass_without_the_runs_writes_nothing_and_fails(table1, tmp_path, capsys, monkeypatch):
    """Run without the run folders, the script must not erase the figures the tables hold."""
    import torch

    monkeypatch.setenv("EVSTEREO_NO_PROGRESS", "1")
    threads = torch.get_num_threads()  # the script runs torch on one thread
    written = [table1.JSON_OUT, table1.MD_OUT, table1.RECIPE]
    before = [p.read_bytes() for p in written]
    try:
        assert table1.main(["--runs", str(tmp_path / "no-runs")]) == 1
    finally:
        torch.set_num_threads(threads)
    assert [p.read_bytes() for p in written] == before
    err = capsys.readouterr().err
    assert "have no run under" in err and "nothing written" in err and "--allow-missing" in err


def test_rows_losing_figures_reads_the_written_table(table1, tmp_path):
    import json

    old = tmp_path / "table1.json"
    old.write_text(json.dumps({"rows": [{"name": "a", "epe": 1.0}, {"name": "b", "epe": None}]}))
    rows = [{"name": n, "status": s} for n, s in (("a", "not run"), ("b", "not run"), ("c", "ok"))]
    assert table1.rows_losing_figures(rows, old) == ["a"]
    assert table1.rows_losing_figures(rows, tmp_path / "absent.json") == []
