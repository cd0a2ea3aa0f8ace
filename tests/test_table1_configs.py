"""Every config under configs/table1/ carries a valid ``row:`` block that agrees with its
training keys, its parents exist, and the training plan trains every run after its source."""

from __future__ import annotations

from pathlib import Path

import pytest

from evstereo.errors import ConfigError
from evstereo.eval.table1 import (
    PAPER_ROWS,
    load_table1,
    paper_stems,
    read_table1_config,
    rows_needed,
    run_dir,
    train_command,
)
from evstereo.train import load_train_config

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs" / "table1"


@pytest.fixture(scope="module")
def table1():
    return load_table1(CONFIGS)


def network_of(configs, stem):
    """The net of a config: its own architecture, else its parent's."""
    config = configs[stem]
    model = config.raw.get("model")
    if isinstance(model, dict):
        return model["name"]
    if isinstance(model, str):
        return model.rpartition("-")[0]
    return network_of(configs, config.row.parent)


def test_every_config_has_a_row_block_that_fits_its_training_keys(table1):
    assert len(table1) == len(list(CONFIGS.glob("*.yaml")))
    for stem, config in table1.items():
        row = config.row
        assert network_of(table1, stem) == row.network, stem
        if not config.trains:
            assert row.losses == "none" and config.evaluate is not None, stem
            assert row.recon == config.evaluate.recon, stem
            continue
        train = load_train_config(config.path)  # strict: the row block is accepted and kept
        assert train.row["label"] == row.label, stem
        assert train.name == f"table1-{stem}", stem
        assert str(train.data.val_dir) == "data/synth-target-val", stem  # never the test set
        right = train.data.right_input
        expected = {"gray": "gray", "voxel": "voxel"}.get(right, train.data.recon)
        assert row.recon == expected, stem
        if row.losses == "supervised":
            assert train.mode == "supervised", stem
        else:
            assert train.mode == "self_supervised", stem
            cc, itn = train.loss.weight_cc, train.loss.weight_itn
            assert (cc > 0 and itn > 0) == (row.losses == "gd+sm+cc+itn"), stem


def test_the_paper_rows_cover_the_paper_and_have_three_seeds(table1):
    paper = paper_stems(table1)
    assert {table1[s].row.paper_row for s in paper} == set(PAPER_ROWS)
    assert {table1[s].row.recon for s in paper} >= {"e2vid", "firenet", "voxel", "gray"}
    assert {table1[s].row.network for s in paper} == {"aanet", "deeppruner"}
    for stem in paper:
        assert len(table1[stem].row.seeds) >= 3, stem


def test_plan_trains_every_run_after_its_source(table1):
    order = rows_needed(table1, list(table1))
    position = {run: k for k, run in enumerate(order)}
    assert len(position) == len(order)
    for stem, seed in order:
        parent = table1[stem].row.parent
        if parent is not None and table1[parent].trains:
            seeds = table1[parent].row.seeds
            source = (parent, seed if seed in seeds else seeds[0])
            assert position[source] < position[(stem, seed)], (stem, seed)


def test_train_command_names_the_seed_and_its_parent_run(table1):
    command = train_command(table1, "all-star-pf-h5", 2, "runs/table1", ROOT)
    assert "--config configs/table1/all-star-pf-h5.yaml" in command
    assert "--out runs/table1/all-star-pf-h5/seed2" in command and "--set seed=2" in command
    assert "init_from.path=runs/table1/gd+sm-star-pf-h5/seed2/model.safetensors" in command
    seed0 = train_command(table1, "all-star-pf-h5", 0, "runs/table1", ROOT)
    assert "init_from.path" not in seed0  # the config's own path is seed 0's
    assert run_dir("runs/table1", "x", 1) == Path("runs/table1/x/seed1")


def write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


ROW = """row:
  label: {label}
  recon: firenet
  network: aanet
  losses: {losses}
  features: {features}
  parent: {parent}
  seeds: [0, 1]
{extra}"""


def test_bad_row_blocks_are_errors_that_say_what_is_wrong(tmp_path):
    (tmp_path / "a").mkdir()
    write(tmp_path / "a" / "x.yaml", "name: x\n")
    with pytest.raises(ConfigError, match="no 'row:' block"):
        read_table1_config(tmp_path / "a" / "x.yaml")
    bad = ROW.format(
        label="x", losses="gd+sm", features="shared", parent="null", extra="  paper_row: gd+sm*\n"
    )
    write(tmp_path / "a" / "x.yaml", bad)
    with pytest.raises(ConfigError, match="features per modality"):
        read_table1_config(tmp_path / "a" / "x.yaml")
    write(
        tmp_path / "a" / "x.yaml",
        ROW.format(label="x", losses="gd+sm", features="shared", parent="nowhere", extra=""),
    )
    with pytest.raises(ConfigError, match="row.parent 'nowhere' is not a config"):
        load_table1(tmp_path / "a")
    write(
        tmp_path / "a" / "x.yaml",
        ROW.format(
            label="x", losses="none", features="shared", parent="null", extra="  colour: red\n"
        ),
    )
    with pytest.raises(ConfigError, match="unknown key"):
        read_table1_config(tmp_path / "a" / "x.yaml")
    bad_why = {
        "  why:\n    agreed: because\n": r"row.why has keys \['agreed'\]",
        '  why:\n    agrees: ""\n': "non-empty sentence",
    }
    for extra, message in bad_why.items():
        row = ROW.format(label="x", losses="none", features="shared", parent="null", extra=extra)
        write(tmp_path / "a" / "x.yaml", row)
        with pytest.raises(ConfigError, match=message):
            read_table1_config(tmp_path / "a" / "x.yaml")


def test_a_new_config_with_a_row_block_joins_the_sweep(tmp_path, table1):
    folder = tmp_path / "configs"
    folder.mkdir()
    for config in table1.values():
        write(folder / config.path.name, config.path.read_text(encoding="utf-8"))
    text = (CONFIGS / "voxel-star-pf.yaml").read_text(encoding="utf-8")
    text = text.replace('label: "voxel* (full pretrain)"', 'label: "voxel* (new recipe)"')
    write(folder / "voxel-star-new.yaml", text.replace('  paper_row: "all*"\n', ""))
    configs = load_table1(folder)
    assert "voxel-star-new" in configs and configs["voxel-star-new"].row.paper_row is None
    assert "voxel-star-new" not in paper_stems(configs)


def test_the_plan_overrides_load_as_a_training_config(table1):
    command = train_command(table1, "all-star-e2vid-pf-h5", 1, "runs/table1", ROOT).split()
    overrides = tuple(command[k + 1] for k, arg in enumerate(command) if arg == "--set")
    config = load_train_config(ROOT / command[command.index("--config") + 1], overrides)
    assert config.seed == 1
    assert config.init_from.path == Path(
        "runs/table1/gd+sm-star-e2vid-pf-h5/seed1/model.safetensors"
    )
    assert config.row["paper_row"] == "all*"
