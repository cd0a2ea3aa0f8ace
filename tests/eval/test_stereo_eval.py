"""evaluate_stereo and `evstereo eval stereo` on a tiny generated data set."""

from __future__ import annotations

import json
import math

import pytest

from evstereo.cli import evaluate as _evaluate  # noqa: F401  (registers `eval stereo`)
from evstereo.cli import main
from evstereo.data import SyntheticStereo
from evstereo.errors import ConfigError, FormatError
from evstereo.eval.stereo_eval import evaluate_stereo
from evstereo.sim.dataset import SimConfig, generate_dataset

TINY = SimConfig(
    name="tiny-eval",
    family="target",
    height=32,
    width=48,
    sequences=2,
    frames=2,
    fps=25.0,
    exposure_ms=6.0,
    lead_ms=50.0,
    supersample=1,
    right_supersample=1,
    seed=11,
    preview=False,
)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth-eval")
    generate_dataset(TINY, out)
    return out


pytestmark = pytest.mark.usefixtures("one_thread")


def check_figures(figures):
    assert 0 <= figures["epe"] < 48
    for key in ("bad1", "bad3", "bad5"):
        assert 0 <= figures[key] <= 1
    assert figures["bad1"] >= figures["bad3"] >= figures["bad5"]
    assert figures["n_valid"] > 0


@pytest.mark.parametrize("right", ["gray", "voxel", "recon:filter"])
def test_sgbm_evaluation(root, right):
    result = evaluate_stereo("sgbm", root, right=right)
    dataset = SyntheticStereo(root)
    check_figures(result)
    assert result["model"] == "sgbm" and result["right_input"] == right
    assert result["n_frames"] == len(dataset)
    assert sorted(result["per_sequence"]) == ["seq_00000", "seq_00001"]
    assert sum(s["n_valid"] for s in result["per_sequence"].values()) == result["n_valid"]
    assert sum(s["n_frames"] for s in result["per_sequence"].values()) == len(dataset)
    for figures in result["per_sequence"].values():
        check_figures(figures)
    assert 0 <= result["sgbm"]["invalid_fraction"] <= 1
    assert result["sgbm"]["numDisparities"] == 48


def test_gray_beats_the_voxel_sum(root):
    gray = evaluate_stereo("sgbm", root, right="gray")
    voxel = evaluate_stereo("sgbm", root, right="voxel")
    assert gray["epe"] < voxel["epe"]


def test_limit_and_max_disp(root):
    result = evaluate_stereo("sgbm", root, right="gray", limit=1, max_disp=5.0)
    assert result["n_frames"] == 1 and result["limit"] == 1
    full = evaluate_stereo("sgbm", root, right="gray", limit=1)
    assert result["n_valid"] <= full["n_valid"]
    assert result["sgbm"]["numDisparities"] == 16


def test_default_right_input_is_named(root):
    result = evaluate_stereo("sgbm", root, limit=1)
    assert result["right_input"] in ("voxel", "recon:firenet", "recon:e2vid")
    assert result["right_input_note"]


def test_a_saved_model_evaluates(root, tmp_path):
    from evstereo.testing import tiny_stereo_run

    run = tiny_stereo_run(tmp_path / "run")
    result = evaluate_stereo(str(run), root, limit=2, batch_size=2)
    assert result["right_input"] == "voxel" and result["n_frames"] == 2
    assert math.isfinite(result["epe"]) and result["epe"] >= 0
    assert result["card"]["command"] == "pytest"


def test_cli_writes_the_json(root, tmp_path):
    out = tmp_path / "sgbm.json"
    code = main(
        [
            "eval",
            "stereo",
            "--model",
            "sgbm",
            "--data",
            str(root),
            "--json",
            str(out),
            "--right",
            "voxel",
            "--limit",
            "3",
        ]
    )
    assert code == 0
    result = json.loads(out.read_text())
    assert {
        "epe",
        "bad1",
        "bad3",
        "bad5",
        "n_valid",
        "per_sequence",
        "model",
        "data_dir",
        "right_input",
        "command",
    } <= set(result)
    assert result["command"].startswith("evstereo eval stereo --model sgbm")
    assert result["data_dir"] == str(root) and result["n_frames"] == 3
    check_figures(result)


def test_errors(root, tmp_path, capsys):
    with pytest.raises(ConfigError, match="'gray', 'voxel' or 'recon:<name>'"):
        evaluate_stereo("sgbm", root, right="depth")
    with pytest.raises(ConfigError, match="sgbm only"):
        evaluate_stereo(str(tmp_path), root, right="gray")
    with pytest.raises(ConfigError, match="limit"):
        evaluate_stereo("sgbm", root, right="gray", limit=0)
    with pytest.raises(FormatError, match="does not exist"):
        evaluate_stereo("sgbm", tmp_path / "nowhere", right="gray")
    code = main(
        ["eval", "stereo", "--model", "no-such-model", "--data", str(root),
         "--json", str(tmp_path / "x.json")]
    )  # fmt: skip
    assert code == 2
    assert "no stereo model named 'no-such-model' is shipped" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()
