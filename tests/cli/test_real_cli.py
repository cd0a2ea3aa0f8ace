"""`evstereo eval real`, `evstereo info --model` and the limits `evstereo predict` prints."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from evstereo.cli import main
from tests.eval.test_real_benchmark import write_scene


def test_eval_real_on_a_written_scene(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    write_scene(tmp_path / "data" / "middlebury2003-teddy")
    out = tmp_path / "real.json"
    argv = ["eval", "real", "--data", str(tmp_path / "data"), "--quick"]
    assert main([*argv, "--models", "edge-sgbm,constant", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert [r["model"] for r in result["rows"]] == ["edge-sgbm", "constant"] * 2
    assert result["cases"][0] == "middlebury2003-teddy/pan/clean/14x23"  # scaled by 160 / 450
    assert "constant" in capsys.readouterr().out
    assert main(["eval", "real", "--data", str(tmp_path), "--quick"]) == 2  # no scene folder
    assert main([*argv, "--full", "--models", "constant"]) == 2


def test_eval_real_pretrain_row_takes_a_run(tmp_path: Path) -> None:
    """``--pretrain RUN`` scores that intensity-intensity net in the pretrain-gray rows; an
    event net there is one line, exit 2."""
    from evstereo.testing import tiny_stereo_run

    write_scene(tmp_path / "data" / "middlebury2003-teddy")
    out = tmp_path / "real.json"
    argv = ["eval", "real", "--data", str(tmp_path / "data"), "--quick", "--models"]
    gray = tiny_stereo_run(tmp_path / "gray", right_input="gray")
    assert main([*argv, "pretrain-gray", "--pretrain", str(gray), "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["model"] for r in rows] == ["pretrain-gray"] * 2
    voxel = tiny_stereo_run(tmp_path / "voxel")
    assert main([*argv, "pretrain-gray", "--pretrain", str(voxel)]) == 2


def test_info_model(capsys: pytest.CaptureFixture) -> None:
    assert main(["info", "--model", "default", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["max_disp_px"] == 48.0 and summary["trained_size"] == [96, 128]
    assert summary["limits"].startswith("disparity range 0-48 px, trained on 96x128 crops")
    assert main(["info", "--model", "edge-sgbm"]) == 0
    assert "not trained" in capsys.readouterr().out
    assert main(["info"]) == 2
    assert "one of the two" in capsys.readouterr().err
    assert main(["info", "--model", "no-such-model"]) == 2
