"""``evstereo train``: a run, config errors as one line with exit code 2, resume."""

from __future__ import annotations

import json

import pytest
import yaml

from evstereo.cli import main
from evstereo.config import to_dict
from tests.train.train_helpers import tiny_config

pytestmark = pytest.mark.usefixtures("one_thread")


def _config_file(tmp_path, tiny_data, **changes):
    cfg = tiny_config(tiny_data, tmp_path / "unused", **changes)
    data = to_dict(cfg)
    data.pop("out_dir")
    path = tmp_path / "train.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_cli_trains_overrides_and_resumes(tiny_data, tmp_path, capsys):
    path = _config_file(tmp_path, tiny_data, steps=1)
    run = tmp_path / "run"
    args = ["train", "--config", str(path), "--out", str(run), "--set", "optimizer.lr=2e-3"]
    assert main(args) == 0
    assert "1 steps" in capsys.readouterr().out
    card = json.loads((run / "model.json").read_text())
    assert card["train_config"]["optimizer"]["lr"] == 2e-3
    assert card["command"].startswith("evstereo")
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["model"]["widths"] == [8, 8, 8]
    # continue the same run two more steps (the recipe must stay the same)
    assert main(["train", "--config", str(path), "--out", str(run), "--set", "steps=3"]) == 2
    assert "optimizer.lr" in capsys.readouterr().err
    assert main([*args, "--set", "steps=3"]) == 0
    assert "resumed at step 1" in capsys.readouterr().out
    assert main(["train", "--resume", "--out", str(run)]) == 0  # no config: the checkpoint's
    assert "resumed at step 3" in capsys.readouterr().out


def test_cli_config_errors_are_one_line(tiny_data, tmp_path, capsys):
    path = _config_file(tmp_path, tiny_data)
    code = main(["train", "--config", str(path), "--set", "data.bogus=1"])
    err = capsys.readouterr().err
    assert code == 2 and "bogus" in err and "Traceback" not in err
    assert main(["train", "--config", str(tmp_path / "absent.yaml")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["train", "--resume", "--out", str(tmp_path / "empty")]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    assert main(["train"]) == 2
    assert "--config" in capsys.readouterr().err
