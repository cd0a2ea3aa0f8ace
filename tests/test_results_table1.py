"""scripts/results_table1.py on tiny fake runs: seed means, the paper column, a missing run,
and ``evstereo export``'s card."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from evstereo.sim.dataset import SimConfig, generate_dataset
from evstereo.testing import tiny_stereo_run

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.usefixtures("one_thread")


def tiny_set(out: Path, seed: int) -> Path:
    config = SimConfig(
        name=f"tiny-{seed}",
        family="target",
        height=32,
        width=48,
        sequences=1,
        frames=2,
        fps=25.0,
        exposure_ms=6.0,
        lead_ms=50.0,
        supersample=1,
        right_supersample=1,
        seed=seed,
        preview=False,
    )
    generate_dataset(config, out)
    return out


ROW = """row:
  label: "{label}"
  recon: {recon}
  network: aanet
  losses: {losses}
  features: {features}
  parent: {parent}
  seeds: [0, 1]
{extra}"""
CONFIGS = {
    "pre": dict(
        label="pre", recon="voxel", losses="supervised", features="shared", parent="null", extra=""
    ),
    "up": dict(
        label="upper tiny",
        recon="gray",
        losses="supervised",
        features="shared",
        parent="pre",
        extra='  paper_row: "upper"\ninit_from: {path: runs/pre/seed0/model.safetensors}\n',
    ),
    "warm": dict(
        label="gd+sm* tiny",
        recon="voxel",
        losses="gd+sm",
        features="modality_specific",
        parent="pre",
        extra='  paper_row: "gd+sm*"\ninit_from: {path: runs/pre/seed0/model.safetensors}\n',
    ),
    "star": dict(
        label="all* tiny",
        recon="voxel",
        losses="gd+sm+cc+itn",
        features="modality_specific",
        parent="warm",
        extra=(
            '  paper_row: "all*"\n  why:\n    agrees: "tiny nets decide nothing."\n'
            '    disagrees: "tiny nets decide nothing."\n'
            '    undecided: "tiny nets decide nothing."\n'
            "init_from: {path: runs/warm/seed0/model.safetensors}\n"
        ),
    ),
}


EVAL_ONLY = """row:
  label: "baseline tiny"
  recon: filter
  network: aanet
  losses: none
  features: shared
  parent: gpre
  seeds: [0, 1]
  paper_row: "baseline"
evaluate:
  right_input: recon
  recon: filter
"""


@pytest.fixture(scope="module")
def script(load_script):
    return load_script("results_table1")


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("table1")
    configs = root / "configs"
    configs.mkdir()
    for stem, fields in CONFIGS.items():
        (configs / f"{stem}.yaml").write_text(ROW.format(**fields), encoding="utf-8")
    for k, stem in enumerate(CONFIGS):
        for seed in (0, 1):
            tiny_stereo_run(root / "runs" / stem / f"seed{seed}", seed=10 * k + seed)
    (configs / "gpre.yaml").write_text(
        ROW.format(
            label="gray pre",
            recon="gray",
            losses="supervised",
            features="shared",
            parent="null",
            extra="",
        ),
        encoding="utf-8",
    )
    (configs / "base.yaml").write_text(EVAL_ONLY, encoding="utf-8")
    for seed in (0, 1):
        tiny_stereo_run(root / "runs" / "gpre" / f"seed{seed}", seed=50 + seed, right_input="gray")
    test, val = tiny_set(root / "test", 11), tiny_set(root / "val", 12)
    return {
        "root": root,
        "args": [
            "--configs",
            str(configs),
            "--runs",
            str(root / "runs"),
            "--test",
            str(test),
            "--val",
            str(val),
        ],
    }


def test_tables_hold_seed_means_and_the_paper_column(script, world, tmp_path):
    out = tmp_path / "out"
    assert script.main([*world["args"], "--out", str(out)]) == 0
    payload = json.loads((out / "table1.json").read_text(encoding="utf-8"))
    rows = {(r["name"], r["recon"]): r for r in payload["rows"]}
    assert set(rows) == {
        ("upper", "gray"),
        ("gd+sm*", "voxel"),
        ("all*", "voxel"),
        ("baseline", "filter"),
        ("sgbm", "voxel"),
        ("edge-sgbm", "voxel"),
        ("constant", "none"),
    }
    base = rows[("baseline", "filter")]  # evaluation only: the parent's two seeds, recon input
    assert base["seeds"] == [0, 1] and base["epe_std"] is not None
    runs = [s["run"].split("/")[-2:] for s in base["per_seed"]]
    assert runs == [["gpre", "seed0"], ["gpre", "seed1"]] and base["commands"] == []
    star = rows[("all*", "voxel")]
    assert star["seeds"] == [0, 1] and star["status"] == "ok" and star["network"] == "aanet"
    epes = [s["epe"] for s in star["per_seed"]]
    assert epes[0] != epes[1]  # two different nets
    assert star["epe"] == pytest.approx(sum(epes) / 2)
    assert star["epe_std"] == pytest.approx(abs(epes[0] - epes[1]) / 2**0.5)
    for key in ("bad1", "bad3", "bad5", "val_epe"):
        assert 0 <= star[key] < 48
    assert rows[("upper", "gray")]["paper"]["figures"] == "0.712 / 0.123 / 0.027 / 0.015"
    assert star["paper"] is None  # the paper has no voxel-grid rows
    assert rows[("sgbm", "voxel")]["seeds"] == [] and rows[("sgbm", "voxel")]["epe"] > 0
    constant = rows[("constant", "none")]
    assert constant["epe"] > 0 and constant["seeds"] == [] and "constant (" in constant["label"]
    assert "measured learned rows are below it" in constant["sentence"]
    assert "The paper has this row below gd+sm*" in star["sentence"]
    assert star["verdict"] in ("agrees", "disagrees", "undecided")
    assert star["why"] == "Why we think so: tiny nets decide nothing."
    md = (out / "table1.md").read_text(encoding="utf-8")
    assert f"{star['epe']:.2f} ± {star['epe_std']:.2f}" in md
    assert "0.712 / 0.123 / 0.027 / 0.015" in md and "await training" not in md
    assert "Why we think so: tiny nets decide nothing." in md
    sweep = (out / "sweep.md").read_text(encoding="utf-8")
    assert "pre" in sweep and json.loads((out / "table1.json").read_text())["sweep"][0][
        "seeds"
    ] == [0, 1]
    chosen = payload["shipping_candidates"]
    assert chosen["default"]["config"].endswith(("warm.yaml", "star.yaml"))
    assert "evstereo export" in chosen["default"]["command"]
    assert chosen["default"]["command"].split("--as ")[1].startswith("default ")
    assert chosen["voxel"]["recon"] == "voxel" and "--as voxel" in chosen["voxel"]["command"]
    assert "firenet" not in chosen  # the toy world has no FireNet row
    assert chosen["default"]["row_val_epe"] <= chosen["voxel"]["row_val_epe"]
    assert "| `voxel` |" in md


def test_a_missing_run_fails_and_leaves_the_tables_untouched(script, world, tmp_path, capsys):
    out = tmp_path / "out"
    assert script.main([*world["args"], "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    runs = world["root"] / "runs"
    gone = runs / "star" / "seed1"
    gone.rename(runs / "star-seed1-away")
    try:
        assert script.main([*world["args"], "--out", str(out)]) == 1
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
        err = capsys.readouterr().err
        assert "star/seed1 absent" in err and "nothing written" in err and "--allow-missing" in err
        assert script.main([*world["args"], "--out", str(out), "--allow-missing"]) == 0
        rows = json.loads((out / "table1.json").read_text(encoding="utf-8"))["rows"]
        star = next(r for r in rows if r["name"] == "all*")
        assert star["status"] == "partial" and star["seeds"] == [0] and star["epe_std"] is None
    finally:
        (runs / "star-seed1-away").rename(gone)


def test_a_sweep_row_whose_figures_are_written_is_not_erased(script, world, tmp_path, capsys):
    out = tmp_path / "out"
    assert script.main([*world["args"], "--out", str(out)]) == 0
    before = (out / "sweep.md").read_bytes()
    runs = world["root"] / "runs"
    (runs / "pre" / "seed1").rename(runs / "pre-seed1-away")
    try:
        assert script.main([*world["args"], "--out", str(out)]) == 1
        assert (out / "sweep.md").read_bytes() == before
        assert "pre.yaml" in capsys.readouterr().err
    finally:
        (runs / "pre-seed1-away").rename(runs / "pre" / "seed1")


def test_a_row_whose_reconstruction_weights_are_absent_is_reported(script, world, tmp_path, capsys):
    configs = tmp_path / "configs"
    shutil.copytree(world["root"] / "configs", configs)
    long = EVAL_ONLY.replace("baseline tiny", "long firenet").replace(
        '  paper_row: "baseline"\n', ""
    )
    long = long.replace("recon: filter\n", "recon: firenet\n")
    long += "  recon_weights: runs/nowhere/m.safetensors\n"
    (configs / "fl.yaml").write_text(long, encoding="utf-8")
    args = [*world["args"]]
    args[args.index("--configs") + 1] = str(configs)
    out = tmp_path / "out"
    assert script.main([*args, "--out", str(out), "--allow-missing"]) == 0
    sweep = json.loads((out / "table1.json").read_text(encoding="utf-8"))["sweep"]
    row = next(r for r in sweep if r["label"] == "long firenet")
    assert row["status"] == "not run" and row["seeds"] == []
    assert "reconstruction weights runs/nowhere/m.safetensors absent" in row["reason"]


def test_plan_prints_each_seed_after_its_parent(script, world, capsys):
    assert script.main([*world["args"], "--plan"]) == 0
    lines = capsys.readouterr().out.splitlines()
    outs = [line.split("--out ")[1].split()[0] for line in lines]
    assert (
        outs.index(f"{world['root'] / 'runs'}/pre/seed1".replace(str(ROOT) + "/", ""))
        < outs.index(f"{world['root'] / 'runs'}/warm/seed1")
        < outs.index(f"{world['root'] / 'runs'}/star/seed1")
    )


def test_export_writes_a_card_naming_the_split_that_chose_it(world, tmp_path):
    from evstereo.cli import main

    args = world["args"]
    test, val = args[args.index("--test") + 1], args[args.index("--val") + 1]
    run = world["root"] / "runs" / "star" / "seed1"
    dest = tmp_path / "weights"
    assert (
        main(
            ["export", str(run), "--as", "tiny", "--val", val, "--test", test, "--dest", str(dest)]
        )
        == 0
    )
    card = json.loads((dest / "stereo-tiny.json").read_text(encoding="utf-8"))
    assert card["selection"]["split"] == "validation" and card["selection"]["data_dir"] == val
    assert card["metrics"]["benchmark"]["split"] == "test"
    assert card["metrics"]["benchmark"]["data_dir"] == test
    assert 0 < card["selection"]["epe"] < 48 and card["selection"]["n_frames"] > 0
    assert (dest / "stereo-tiny.safetensors").is_file()
    assert (
        main(["export", str(run), "--as", "x", "--val", val, "--test", val, "--dest", str(dest)])
        == 2
    )  # the same set cannot both choose and test


def test_export_refuses_a_run_trained_with_ground_truth(world, tmp_path):
    from evstereo.errors import ConfigError
    from evstereo.eval.ship import ship_run
    from evstereo.stereo.weights import card_path

    run = tiny_stereo_run(tmp_path / "sup")
    card = json.loads(card_path(run / "model.safetensors").read_text())
    card["mode"] = "supervised"
    card_path(run / "model.safetensors").write_text(json.dumps(card))
    with pytest.raises(ConfigError, match="trained with ground truth"):
        ship_run(run, "x", dest=tmp_path / "w", val_dir=tmp_path / "v", test_dir=tmp_path / "t")
