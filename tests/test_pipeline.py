"""StereoPipeline: loading saved weights with their card, prediction shapes, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from evstereo.errors import ConfigError, EmptyWindowError, EvStereoError, ShapeError, WeightsError
from evstereo.pipeline import ModelInputs, StereoPipeline, resolve_weights
from evstereo.stereo import AANetOptions, Modality, StereoConfig, build
from evstereo.testing import random_events
from evstereo.train.export import WEIGHTS_NAME, save_stereo_weights

H, W = 24, 40


def tiny_net(right: Modality, name: str = "aanet") -> torch.nn.Module:
    torch.manual_seed(0)
    config = StereoConfig(
        name=name,
        max_disp_px=16,
        left_modality=Modality("image", 1),
        right_modality=right,
        scales=(4, 8, 16),
        stem_width=4,
        widths=(4, 4, 4),
        feature_width=4,
        refinement_scales=(2,),
        refinement_width=4,
        aanet=AANetOptions(num_fusions=1, num_deformable=0),
    )
    return build(config)


def save_run(folder, right: Modality, data: dict) -> None:
    """A run folder as training writes it: model.safetensors and its model.json card."""
    card = {"command": "pytest", "data": data, "seed": 0, "metrics": {}}
    save_stereo_weights(tiny_net(right), folder / WEIGHTS_NAME, card)


pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture
def voxel_run(tmp_path):
    save_run(
        tmp_path, Modality("voxel", 3), {"right_input": "voxel", "num_bins": 3, "window_ms": 20}
    )
    return tmp_path


def test_an_unknown_name_is_not_shipped_and_says_how_to_get_one():
    with pytest.raises(WeightsError) as info:
        StereoPipeline.load("no-such-model")
    message = str(info.value)
    assert "no stereo model named 'no-such-model' is shipped" in message
    assert "evstereo train" in message and "run folder" in message
    assert isinstance(info.value, EvStereoError)


def test_lazy_attribute():
    import evstereo

    assert evstereo.StereoPipeline is StereoPipeline


def test_voxel_model_predicts_the_left_size(voxel_run, rng):
    pipe = StereoPipeline.load(voxel_run)
    assert pipe.inputs == ModelInputs(left_channels=1, right="voxel", num_bins=3, window_ms=20.0)
    left = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    events = random_events(rng, 3000, H, W, span_us=40_000)
    d_left, d_right = pipe.predict(left, events)
    for d in (d_left, d_right):
        assert d.shape == (H, W) and d.dtype == np.float32
        assert np.isfinite(d).all() and d.min() >= 0
    # a gray left image and an explicit window give the same kind of output
    d_gray, _ = pipe.predict(left[..., 0], events, t_end_us=30_000, window_ms=10)
    assert d_gray.shape == (H, W)


def test_paths_resolve_to_the_same_weights(voxel_run):
    weights = voxel_run / WEIGHTS_NAME
    assert resolve_weights(voxel_run) == weights
    assert resolve_weights(weights) == weights
    assert resolve_weights(weights.with_suffix(".json")) == weights
    a = StereoPipeline.load(voxel_run).net.state_dict()
    b = StereoPipeline.load(str(weights)).net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_recon_model_uses_the_card_reconstructor(tmp_path, rng):
    save_run(tmp_path, Modality("recon", 1), {"right_input": "recon", "recon": "filter"})
    pipe = StereoPipeline.load(tmp_path)
    assert pipe.inputs.describe() == "recon:filter" and pipe.reconstructor.name == "filter"
    events = random_events(rng, 2000, H, W, span_us=60_000)
    d_left, _ = pipe.predict(rng.random((H, W, 3)).astype(np.float32), events)
    assert d_left.shape == (H, W) and d_left.min() >= 0


def test_gray_model_takes_the_right_image(tmp_path, rng):
    save_run(tmp_path, Modality("image", 1), {"right_input": "gray"})
    pipe = StereoPipeline.load(tmp_path)
    image = rng.random((H, W)).astype(np.float32)
    d_left, _ = pipe.predict(image, image)
    assert d_left.shape == (H, W)
    with pytest.raises(ConfigError, match="gray frame"):
        pipe.predict(image, random_events(rng, 10, H, W))


def test_predict_batch_shapes(voxel_run):
    pipe = StereoPipeline.load(voxel_run)
    d_left, d_right = pipe.predict_batch(torch.rand(2, 1, H, W), torch.randn(2, 3, H, W))
    assert d_left.shape == d_right.shape == (2, 1, H, W)
    assert float(d_left.min()) >= 0


def test_errors(voxel_run, tmp_path, rng):
    pipe = StereoPipeline.load(voxel_run)
    left = np.zeros((H, W), np.uint8)
    with pytest.raises(ShapeError, match="evstereo rectify"):
        pipe.predict(left, random_events(rng, 100, H + 2, W))
    with pytest.raises(EmptyWindowError, match="no events in the window"):
        pipe.predict(left, random_events(rng, 100, H, W, span_us=1000), t_end_us=900_000)
    with pytest.raises(WeightsError, match="no stereo model named 'nope'"):
        StereoPipeline.load("nope")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(WeightsError, match="has no model.safetensors"):
        StereoPipeline.load(empty)
    with pytest.raises(WeightsError, match="no stereo weights"):
        StereoPipeline.load(tmp_path / "missing.safetensors")


def test_card_that_contradicts_the_architecture():
    card = {
        "architecture": {"right_modality": {"kind": "voxel", "channels": 5}},
        "data": {"right_input": "recon"},
    }
    with pytest.raises(WeightsError, match="does not fit"):
        ModelInputs.from_card(card)
    assert dataclasses.replace(ModelInputs(), right="voxel").describe() == "voxel"
