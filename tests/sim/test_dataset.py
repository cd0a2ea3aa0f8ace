"""Sequence generation, the HDF5 layout, determinism, index.json, previews and the CLI."""

from __future__ import annotations

import dataclasses
import json

import h5py
import numpy as np
import pytest

from evstereo.config import load_config
from evstereo.errors import ConfigError
from evstereo.sim.dataset import (
    FORMAT_NAME,
    SimConfig,
    generate_dataset,
    preview_image,
    simulate_sequence,
    write_sequence,
)

TINY = SimConfig(
    name="tiny",
    family="target",
    height=24,
    width=30,
    sequences=2,
    frames=3,
    fps=50.0,
    exposure_ms=8.0,
    lead_ms=20.0,
    supersample=2,
    right_supersample=1,
    seed=5,
    max_subframe_motion_px=0.05,
)


@pytest.fixture(scope="module")
def sequence():
    return simulate_sequence(TINY, 0)


def test_sequence_shapes_and_ranges(sequence):
    T, H, W = 3, 24, 30
    assert sequence.left_sharp.shape == sequence.left_blurred.shape == (T, H, W, 3)
    for name in ("right_gray", "disparity_left", "disparity_right"):
        assert getattr(sequence, name).shape == (T, H, W)
        assert getattr(sequence, name).dtype == np.float32
    assert sequence.frame_t_us.tolist() == [20_000, 40_000, 60_000]
    assert np.all(sequence.exposure_end_us - sequence.exposure_start_us == 8_000)
    assert np.all(sequence.exposure_start_us < sequence.frame_t_us)
    assert 0.0 <= sequence.left_sharp.min() and sequence.left_sharp.max() <= 1.0
    assert 0.0 <= sequence.right_gray.min() and sequence.right_gray.max() <= 1.0
    assert np.isfinite(sequence.disparity_left).all()
    assert sequence.disparity_left.min() > 0 and sequence.disparity_left.max() < 30
    assert len(sequence.events) > 0
    assert sequence.events.t.min() >= 0 and sequence.events.t.max() <= 60_000
    assert (sequence.events.height, sequence.events.width) == (H, W)
    # blur differs from the sharp frame (the scene moves), sub-frames include the frame times
    assert np.abs(sequence.left_blurred - sequence.left_sharp).max() > 1e-3
    assert np.all(np.isin(sequence.frame_t_us, sequence.right_subframe_t_us))


def test_right_subframes_keep_motion_under_half_a_pixel(sequence):
    steps_s = np.diff(sequence.right_subframe_t_us) * 1e-6
    assert np.all(steps_s > 0)
    assert steps_s.max() * sequence.max_speed_px_s <= TINY.max_subframe_motion_px + 1e-6


def test_same_seed_gives_identical_arrays(sequence):
    again = simulate_sequence(TINY, 0)
    for field in dataclasses.fields(sequence):
        a, b = getattr(sequence, field.name), getattr(again, field.name)
        if field.name == "events":
            assert a.equals(b)
        elif isinstance(a, np.ndarray):
            assert np.array_equal(a, b, equal_nan=True), field.name
    other = simulate_sequence(dataclasses.replace(TINY, seed=6), 0)
    assert not np.array_equal(other.left_sharp, sequence.left_sharp)


def test_file_layout(tmp_path, sequence):
    path = write_sequence(tmp_path / "seq_00000.h5", sequence, TINY, 0)
    with h5py.File(path, "r") as f:
        assert f["events/x"].dtype == np.uint16 and f["events/t"].dtype == np.uint32
        assert f["events/p"].dtype == np.uint8 and int(f["t_offset"][()]) == 0
        assert f["ms_to_idx"][0] == 0
        assert f["left/sharp"].dtype == np.uint8 and f["left/sharp"].shape == (3, 24, 30, 3)
        assert f["disparity/left"].dtype == np.float32
        assert np.array_equal(f["disparity/right"][()], sequence.disparity_right)
        assert np.array_equal(f["right/gray"][()], sequence.right_gray)
        assert np.array_equal(f["frame_t_us"][()], sequence.frame_t_us)
        assert f.attrs["format"] == FORMAT_NAME
        assert f.attrs["width"] == 30 and f.attrs["baseline_m"] == pytest.approx(0.16)
        assert f.attrs["left_gamma"] == pytest.approx(2.2)
        assert json.loads(f.attrs["config"])["seed"] == 5
        left = f["left/sharp"][1] / 255.0
    assert np.abs(left - sequence.left_sharp[1]).max() <= 0.5 / 255 + 1e-6
    from evstereo.events.io.dsec import read_dsec

    assert read_dsec(path).equals(sequence.events)


def test_generate_dataset_writes_index_and_previews(tmp_path):
    config = dataclasses.replace(TINY, frames=2)
    index_path = generate_dataset(config, tmp_path / "out", sequences=2, seed=9)
    index = json.loads(index_path.read_text())
    assert index["seed"] == 9 and index["config"]["seed"] == 9
    assert [e["file"] for e in index["sequences"]] == ["seq_00000.h5", "seq_00001.h5"]
    assert index["counts"]["sequences"] == 2 and index["counts"]["frames"] == 4
    assert index["counts"]["events"] == sum(e["events"] for e in index["sequences"])
    for name in ("seq_00000.h5", "seq_00001.h5", "seq_00000.png", "seq_00001.png"):
        assert (tmp_path / "out" / name).is_file()
    # a sequence does not depend on how many are generated
    single = simulate_sequence(dataclasses.replace(config, seed=9), 1)
    with h5py.File(tmp_path / "out" / "seq_00001.h5", "r") as f:
        assert np.array_equal(f["disparity/left"][()], single.disparity_left)


def test_preview_strip(sequence):
    strip = preview_image(sequence)
    assert strip.shape == (24, 90, 3) and strip.dtype == np.uint8


def test_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="family"):
        SimConfig(family="indoor")
    with pytest.raises(ConfigError, match="rig must be one of"):
        SimConfig(rig="kinect")
    with pytest.raises(ConfigError, match="longer than a frame interval"):
        SimConfig(exposure_ms=50.0, fps=25.0)
    with pytest.raises(ConfigError, match="both height and width"):
        SimConfig(height=10)
    bad = tmp_path / "bad.yaml"
    bad.write_text("family: target\nframes: ten\n")
    with pytest.raises(ConfigError, match="frames must be an integer"):
        load_config(SimConfig, bad)


@pytest.mark.parametrize(
    "name",
    [
        "synth-pretrain",
        "synth-target-train",
        "synth-target-test",
        "synth-target-val",
        "recon-val",
        "synth-pretrain-346",
        "synth-target-train-346",
        "synth-target-test-346",
    ],
)
def test_shipped_configs_load(name):
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "configs" / "sim" / f"{name}.yaml"
    config = load_config(SimConfig, path)
    assert config.name == name
    assert config.make_rig().width == (346 if name.endswith("346") else 160)
    assert config.family == ("pretrain" if "pretrain" in name else "target")


def test_cli_simulate(tmp_path):
    from evstereo.cli import main

    config = tmp_path / "tiny.yaml"
    config.write_text(
        "family: pretrain\nheight: 20\nwidth: 24\nframes: 2\nfps: 50.0\nexposure_ms: 5.0\n"
        "lead_ms: 20.0\nsupersample: 1\nright_supersample: 1\npreview: false\n"
    )
    out = tmp_path / "out"
    assert main(["simulate", "--config", str(config), "--out", str(out), "--sequences", "1"]) == 0
    assert (out / "seq_00000.h5").is_file() and (out / "index.json").is_file()
    argv = ["simulate", "--config", str(config), "--out", str(tmp_path / "w")]
    assert main([*argv, "--sequences", "2", "--workers", "2"]) == 0
    assert json.loads((tmp_path / "w" / "index.json").read_text())["timing"]["workers"] == 2
    assert main([*argv, "--workers", "0"]) == 2
    assert not (out / "seq_00000.png").exists()
    assert main(["simulate", "--config", str(tmp_path / "none.yaml"), "--out", str(out)]) == 2


def _h5_arrays(path) -> dict[str, bytes]:
    arrays = {}
    with h5py.File(path, "r") as f:
        f.visititems(
            lambda name, obj: (
                arrays.__setitem__(name, obj[()].tobytes())
                if isinstance(obj, h5py.Dataset)
                else None
            )
        )
    return arrays


def test_workers_write_the_same_sequences(tmp_path):
    """Two worker processes write what one process writes: every array of every file, the
    index entries (timings aside) in sequence order, the previews."""
    config = dataclasses.replace(TINY, frames=2, sequences=3)
    one = json.loads(generate_dataset(config, tmp_path / "one").read_text())
    two = json.loads(generate_dataset(config, tmp_path / "two", workers=2).read_text())
    assert two["timing"]["workers"] == 2 and one["timing"]["workers"] == 1
    drop = [{k: v for k, v in e.items() if k != "seconds"} for e in one["sequences"]]
    assert [{k: v for k, v in e.items() if k != "seconds"} for e in two["sequences"]] == drop
    assert one["counts"] == two["counts"] and one["config"] == two["config"]
    for i in range(3):
        a = _h5_arrays(tmp_path / "one" / f"seq_{i:05d}.h5")
        b = _h5_arrays(tmp_path / "two" / f"seq_{i:05d}.h5")
        assert a.keys() == b.keys() and len(a) > 5
        assert all(a[k] == b[k] for k in a), i
        png = f"seq_{i:05d}.png"
        assert (tmp_path / "one" / png).read_bytes() == (tmp_path / "two" / png).read_bytes()


@pytest.mark.parametrize("workers", [0, -1, True, 2.0])
def test_bad_worker_counts(tmp_path, workers):
    with pytest.raises(ConfigError, match="workers must be a positive count"):
        generate_dataset(TINY, tmp_path, workers=workers)
