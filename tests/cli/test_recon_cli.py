"""Tests of ``evstereo train-recon``, ``evstereo eval recon`` and ``evstereo reconstruct``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from evstereo.cli import main
from evstereo.recon.weights import read_card, shipped_weights_path
from evstereo.viz import read_png
from tests.recon.tiny_sets import FRAMES, HEIGHT, WIDTH, write_tiny_set


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory) -> Path:
    return write_tiny_set(tmp_path_factory.mktemp("recon-cli") / "tiny")


def _write_config(path: Path, data: Path) -> Path:
    path.write_text(
        "\n".join(
            [
                "name: cli-tiny",
                "model: configs/recon/firenet.yaml",
                "model_overrides: [base_channels=4]",
                f"train_dirs: [{data}]",
                "crop: [8, 16]",
                "frame_strides: [1]",
                "batch_size: 1",
                "chunk_length: 2",
                "chunks_per_clip: 1",
                "steps: 2",
                "checkpoint_every: 1",
                "log_every: 1",
                "threads: 1",
            ]
        )
        + "\n"
    )
    return path


def test_train_recon_eval_and_reconstruct(tiny_set, tmp_path, capsys, one_thread):
    config = _write_config(tmp_path / "train.yaml", tiny_set)
    run = tmp_path / "run"
    assert main(["train-recon", "--config", str(config), "--out", str(run)]) == 0
    assert "2 steps" in capsys.readouterr().out
    weights = run / "model.safetensors"
    assert read_card(weights)["architecture"]["base_channels"] == 4
    # resume to more steps through --set
    args = ["train-recon", "--config", str(config), "--out", str(run), "--resume"]
    assert main([*args, "--set", "steps=3"]) == 0
    assert "resumed at step 2" in capsys.readouterr().out

    out_json = tmp_path / "eval.json"
    args = ["eval", "recon", "--model", str(weights), "--data", str(tiny_set)]
    assert main([*args, "--json", str(out_json)]) == 0
    summary = json.loads(out_json.read_text())
    assert {"ssim", "mse", "ssim_affine", "mse_affine", "frames", "per_sequence"} <= set(summary)
    assert summary["frames"] == 2 * FRAMES and 0 <= summary["mse"] <= 1
    assert "SSIM" in capsys.readouterr().out

    frames = tmp_path / "frames"
    args = ["reconstruct", str(tiny_set / "seq_00000.h5"), "--model", str(weights)]
    assert main([*args, "--out", str(frames), "--fps", "100"]) == 0
    pngs = sorted(frames.glob("frame_*.png"))
    assert pngs[0].name == "frame_000000.png" and len(pngs) == 8  # 90 ms at 10 ms
    assert read_png(pngs[0]).shape[:2] == (HEIGHT, WIDTH)
    assert (frames / "contact_sheet.png").is_file()


def test_cli_errors(tiny_set, tmp_path, capsys):
    assert main(["train-recon"]) == 2
    assert "give --config" in capsys.readouterr().err
    args = ["reconstruct", str(tiny_set / "seq_00000.h5"), "--model", "filter"]
    assert main([*args, "--out", str(tmp_path), "--fps", "10", "--window-ms", "5"]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["eval", "recon", "--model", "nope", "--data", str(tiny_set)]) == 2
    assert "unknown model 'nope'" in capsys.readouterr().err
    args = ["eval", "recon", "--model", "firenet", "--data", str(tiny_set)]
    assert main([*args, "--precision", "half"]) == 2
    assert "unknown precision 'half'" in capsys.readouterr().err


def test_eval_recon_bfloat16_agrees_with_float32(tiny_set, tmp_path, one_thread):
    figures = {}
    for precision in ("float32", "bfloat16"):
        out = tmp_path / f"{precision}.json"
        args = ["eval", "recon", "--model", "firenet", "--data", str(tiny_set)]
        assert main([*args, "--precision", precision, "--json", str(out)]) == 0
        figures[precision] = json.loads(out.read_text())
    assert figures["bfloat16"]["precision"] == "bfloat16"
    assert figures["float32"]["precision"] == "float32"
    assert abs(figures["bfloat16"]["ssim"] - figures["float32"]["ssim"]) < 0.01


@pytest.mark.parametrize("model", ["filter", "firenet"])
def test_reconstruct_real_recording(shared_data, tmp_path, model, one_thread):
    source = shared_data / "real-events" / "sample.aedat4"
    if not source.is_file():
        pytest.skip(f"{source} is absent")
    pytest.importorskip("aedat", reason="aedat (the 'formats' extra) is not installed")
    if model != "filter" and not shipped_weights_path(model).is_file():
        pytest.skip(f"no shipped {model} weights in this copy")
    out = tmp_path / model
    assert main(["reconstruct", str(source), "--model", model, "--out", str(out),
                 "--window-ms", "100"]) == 0  # fmt: skip
    frames = np.stack([read_png(p) for p in sorted(out.glob("frame_*.png"))]).astype(float)
    assert frames.shape[0] == 5 and frames.shape[1:3] == (240, 320)
    assert np.isfinite(frames).all()
    assert frames[-1].std() > 1.0  # not a constant image
    assert (out / "contact_sheet.png").stat().st_size > 0
