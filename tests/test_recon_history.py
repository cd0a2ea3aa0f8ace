"""Reconstruction with history: earlier event windows warm a recurrent reconstructor up before
the frame's own window (``recon_history``), in the data set, training, the pipeline and SGBM."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest
import torch

from evstereo.data import SyntheticStereo, collate
from evstereo.data.synthetic import HISTORY_KEY
from evstereo.errors import ConfigError, EmptyWindowError, ShapeError, WeightsError
from evstereo.events.io.dsec import DsecEventsFile
from evstereo.events.representations import to_voxel_grid
from evstereo.inputs import RightInput
from evstereo.pipeline import ModelInputs, StereoPipeline
from evstereo.recon import build as build_recon
from evstereo.stereo import Modality
from evstereo.testing import random_events
from evstereo.train.config import DataConfig
from tests.data.test_synthetic import TINY
from tests.test_pipeline import H, W, save_run

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory):
    """The loader tests' tiny set (20x26, 50 fps) with 4 frames and events from 30 ms before
    the first frame."""
    from evstereo.sim.dataset import generate_dataset

    out = tmp_path_factory.mktemp("history_set")
    generate_dataset(dataclasses.replace(TINY, frames=4, lead_ms=30.0, seed=11), out)
    return out


def test_history_windows_are_the_voxels_of_the_earlier_windows(tiny_set):
    plain = SyntheticStereo(tiny_set, num_bins=3, window_ms=10)
    ds = SyntheticStereo(tiny_set, num_bins=3, window_ms=10, history_windows=3)
    assert len(ds) == len(plain) and HISTORY_KEY not in plain[0]
    for i in (0, len(ds) - 1):
        sample, base = ds[i], plain[i]
        history = sample[HISTORY_KEY]
        assert history.shape == (3, 3, 20, 26) and history.dtype == torch.float32
        # the frame's own window and events are those of the plain data set
        assert torch.equal(sample["right_voxel"], base["right_voxel"])
        assert np.array_equal(sample["right_events"].t, base["right_events"].t)
        seq, k = ds.samples[i]
        with h5py.File(ds._files[seq], "r") as f:
            t = sample["t_us"]
            for j in range(3):  # oldest first: window j ends (3 - j) windows before t - 10 ms
                end = t - 10_000 * (3 - j)
                window = DsecEventsFile(f).read(end - 10_000, end)
                expected = to_voxel_grid(
                    window,
                    3,
                    normalize=True,
                    t_start_us=end - 10_000,
                    t_end_us=end,
                    allow_empty=True,
                )
                np.testing.assert_array_equal(history[j].numpy(), expected)
    batch = collate([ds[0], ds[1]])
    assert batch[HISTORY_KEY].shape == (2, 3, 3, 20, 26)


def test_history_before_the_stream_start_is_zero(tiny_set):
    # the first frame is at 30 ms: with 10 ms windows the third one back ends at 0 ms
    ds = SyntheticStereo(tiny_set, num_bins=2, window_ms=10, history_windows=4)
    first = ds[0]
    assert first["t_us"] == 30_000
    assert float(first[HISTORY_KEY][0].abs().sum()) == 0.0  # [-20, -10) ms
    assert float(first[HISTORY_KEY][1].abs().sum()) == 0.0  # [-10, 0) ms
    assert float(first[HISTORY_KEY][3].abs().sum()) > 0.0  # [10, 20) ms
    with pytest.raises(ValueError, match="history_windows must be >= 0"):
        SyntheticStereo(tiny_set, history_windows=-1)


def test_run_windows_equals_stepping_from_a_fresh_state():
    torch.manual_seed(0)
    rec = build_recon("firenet", pretrained=False)
    windows = torch.randn(2, 3, 5, 16, 20)
    rec.reset()
    for k in range(3):
        expected = rec.step(windows[:, k])
    got = rec.run_windows(windows)
    assert torch.equal(got, expected) and got.shape == (2, 1, 16, 20)
    # the state is forgotten afterwards, and history changes the image
    assert torch.equal(rec.run_windows(windows[:, -1:]), rec.step(windows[:, -1]))
    rec.reset()
    assert not torch.equal(got, rec.run_windows(windows[:, -1:]))
    with pytest.raises(ShapeError, match=r"\(N, K, 5, H, W\) with K >= 1"):
        rec.run_windows(windows[:, 0])
    with pytest.raises(ShapeError):
        rec.run_windows(torch.zeros(2, 0, 5, 16, 20))


def test_training_input_steps_through_the_history(tiny_set):
    data = DataConfig(
        train_dir=tiny_set, right_input="recon", recon="filter", recon_history=2, window_ms=10
    )
    right_input = RightInput.from_config(data, left_channels=1)
    voxel, history = torch.randn(2, 5, 20, 26), torch.randn(2, 2, 5, 20, 26)
    _, with_history = right_input(
        {"left": torch.rand(2, 1, 20, 26), "right_voxel": voxel, HISTORY_KEY: history}
    )
    rec = build_recon("filter")
    expected = rec.run_windows(torch.cat([history, voxel[:, None]], 1), duration_us=10_000)
    assert torch.equal(with_history, expected)
    fresh = RightInput.from_config(dataclasses.replace(data, recon_history=0), left_channels=1)
    _, without = fresh({"left": torch.rand(2, 1, 20, 26), "right_voxel": voxel})
    assert not torch.equal(with_history, without)
    with pytest.raises(ConfigError, match="2 earlier event windows"):
        right_input({"left": torch.rand(2, 1, 20, 26), "right_voxel": voxel})


def test_data_config_checks_the_history():
    with pytest.raises(ConfigError, match="recon_history must be >= 0"):
        DataConfig(train_dir="x", right_input="recon", recon_history=-1)
    with pytest.raises(ConfigError, match="needs data.right_input 'recon', not 'voxel'"):
        DataConfig(train_dir="x", right_input="voxel", recon_history=2)


def test_train_samples_carry_the_history_through_the_crop(tiny_set):
    from evstereo.train.data import TrainSamples

    data = DataConfig(train_dir=tiny_set, right_input="recon", recon_history=2, window_ms=10)
    samples = TrainSamples(tiny_set, data, left_channels=1, with_ground_truth=False, crop=(16, 16))
    item = samples[(1, (0, 0, 0, 3))]
    assert item[HISTORY_KEY].shape == (2, 5, 16, 16) and item["right_voxel"].shape == (5, 16, 16)
    full = samples.base[1]
    top_left = [
        (y, x)
        for y in range(5)
        for x in range(11)
        if torch.equal(full["right_voxel"][..., y : y + 16, x : x + 16], item["right_voxel"])
    ]
    assert top_left, "the voxel is a crop of the full frame's"
    y, x = top_left[0]
    assert torch.equal(full[HISTORY_KEY][..., y : y + 16, x : x + 16], item[HISTORY_KEY])


@pytest.fixture
def history_run(tmp_path):
    data = {"right_input": "recon", "recon": "filter", "window_ms": 20, "recon_history": 3}
    save_run(tmp_path, Modality("recon", 1), data)
    return tmp_path


def test_pipeline_reads_the_history_from_the_card(history_run, rng):
    pipe = StereoPipeline.load(history_run)
    assert pipe.inputs.recon_history == 3
    assert pipe.inputs.describe() == "recon:filter+3 windows"
    events = random_events(rng, 4000, H, W, span_us=100_000)
    windows, window_us = pipe.windows_of(events, t_end_us=100_000)
    assert windows.shape == (4, 5, H, W) and window_us == 20_000
    voxel, _ = pipe.voxel_of(events, t_end_us=100_000)
    assert torch.equal(voxel, windows[-1])
    d_left, d_right = pipe.predict(rng.random((H, W)).astype(np.float32), events, t_end_us=100_000)
    assert d_left.shape == d_right.shape == (H, W)
    # predict is the pipeline's own front end on those windows
    left = torch.from_numpy(rng.random((1, 1, H, W)).astype(np.float32))
    image = pipe.right_from_voxel(windows[-1][None], history=windows[None, :-1])
    rec = build_recon("filter")
    expected = rec.run_windows(windows[None], duration_us=20_000)
    assert torch.equal(image, expected)
    assert pipe.predict_batch(left, image)[0].shape == (1, 1, H, W)


def test_pipeline_history_errors(history_run, rng):
    pipe = StereoPipeline.load(history_run)
    voxel = torch.randn(1, 5, H, W)
    with pytest.raises(ConfigError, match="after 3 earlier event windows.*got none"):
        pipe.right_from_voxel(voxel)
    with pytest.raises(ConfigError, match=r"got shape \(1, 2, 5"):
        pipe.right_from_voxel(voxel, history=torch.randn(1, 2, 5, H, W))
    with pytest.raises(ConfigError, match="history_windows=3"):
        pipe.prepare_batch({"left": torch.rand(1, 3, H, W), "right_voxel": voxel})
    # only the frame's own window must hold events
    events = random_events(rng, 500, H, W, span_us=10_000)
    windows, _ = pipe.windows_of(events, t_end_us=10_000)
    assert float(windows[:-1].abs().sum()) == 0.0
    with pytest.raises(EmptyWindowError, match="no events in the window"):
        pipe.windows_of(events, t_end_us=200_000)
    card = {
        "architecture": {"right_modality": {"kind": "voxel", "channels": 5}},
        "data": {"right_input": "voxel", "recon_history": 2},
    }
    with pytest.raises(WeightsError, match="recon_history 2 needs a 'recon' right input"):
        ModelInputs.from_card(card)


def test_sgbm_with_history(tiny_set):
    from evstereo.eval.stereo_eval import evaluate_stereo

    fresh = evaluate_stereo("sgbm", tiny_set, right="recon:filter")
    warm = evaluate_stereo("sgbm", tiny_set, right="recon:filter", recon_history=2)
    assert warm["right_input"] == "recon:filter+2 windows" and warm["sgbm"]["recon_history"] == 2
    assert warm["n_frames"] == fresh["n_frames"] > 0
    assert "after 2 earlier windows" in warm["right_input_note"]
    assert warm["epe"] != fresh["epe"]
    with pytest.raises(ConfigError, match="needs a --right recon:<name> input"):
        evaluate_stereo("sgbm", tiny_set, right="voxel", recon_history=2)
    with pytest.raises(ConfigError, match="apply to sgbm only"):
        evaluate_stereo("default", tiny_set, recon_history=2)


def test_sgbm_with_own_reconstruction_weights(tiny_set, tmp_path):
    from evstereo.eval.stereo_eval import evaluate_stereo
    from evstereo.recon.weights import save_weights

    torch.manual_seed(3)
    rec = build_recon("firenet", pretrained=False)
    card = {"command": "test", "data": {}, "seed": 3, "metrics": {}}
    path, _ = save_weights(rec.net, rec.net.config, tmp_path / "random.safetensors", card)
    shipped = evaluate_stereo("sgbm", tiny_set, right="recon:firenet", recon_history=1)
    own = evaluate_stereo(
        "sgbm", tiny_set, right="recon:firenet", recon_history=1, recon_weights=path
    )
    assert own["right_input"] == f"recon:firenet ({tmp_path.name}/random.safetensors)+1 windows"
    assert str(path) in own["right_input_note"]
    assert own["n_frames"] == shipped["n_frames"] and own["epe"] != shipped["epe"]
    with pytest.raises(ConfigError, match="learned reconstructor"):
        evaluate_stereo("sgbm", tiny_set, right="recon:filter", recon_weights=path)
    with pytest.raises(ConfigError, match="apply to sgbm only"):
        evaluate_stereo("default", tiny_set, recon_weights=path)


def test_a_run_with_history_records_it_and_predicts_with_it(tiny_set, tmp_path):
    from evstereo.train import train
    from tests.train.train_helpers import tiny_config, tiny_model

    config = tiny_config(
        tiny_set,
        tmp_path / "run",
        steps=1,
        data={
            "right_input": "recon",
            "recon": "filter",
            "recon_history": 2,
            "window_ms": 10,
            "crop": [16, 16],
        },
        model=tiny_model("recon", 1),
    )
    result = train(config)
    pipe = StereoPipeline.load(result.run_dir)
    assert pipe.inputs.recon_history == 2 and pipe.inputs.describe() == "recon:filter+2 windows"
    from evstereo.train.export import read_card

    card = read_card(result.weights)
    assert card["data"]["recon_history"] == 2
    # a card written before "data" recorded the key: the run's train_config says it
    del card["data"]["recon_history"]
    assert ModelInputs.from_card(card).recon_history == 2
    card["train_config"]["data"].pop("recon_history")
    assert ModelInputs.from_card(card).recon_history == 0
