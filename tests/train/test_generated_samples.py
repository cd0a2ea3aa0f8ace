"""Tests of training on generated pairs (``data.generator: natural``): the samples' keys and
shapes, their determinism, the config's checks, and a short run of each mode."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from evstereo.config import from_dict
from evstereo.errors import ConfigError
from evstereo.train.config import DataConfig, TrainConfig
from evstereo.train.data import GeneratedSamples

pytestmark = pytest.mark.usefixtures("one_thread")


def _data(**kw) -> DataConfig:
    base = {"generator": "natural", "crop": (24, 40), "right_input": "gray"}
    return from_dict(DataConfig, {**base, **kw})


def test_gray_samples_carry_ground_truth() -> None:
    data = _data()
    samples = GeneratedSamples(
        data, left_channels=1, with_ground_truth=True, seed=0, length=5, max_disp_px=16
    )
    item = samples[(1, (0, 0, 0, 2))]
    assert item["left"].shape == (1, 24, 40) and item["right_gray"].shape == (1, 24, 40)
    assert item["disparity_left"].shape == item["disparity_right"].shape == (1, 24, 40)
    assert item["sequence"] == "natural" and item["frame_index"] == 1
    again = samples[(1, (0, 0, 0, 2))]
    assert torch.equal(item["left"], again["left"])
    other = samples[(1, (0, 1, 0, 2))]
    assert not torch.equal(item["left"], other["left"])
    with pytest.raises(ConfigError, match="ground truth"):
        GeneratedSamples(
            data, left_channels=1, with_ground_truth=False, seed=0, length=5, max_disp_px=16
        )


def test_event_samples_hold_no_ground_truth_unless_asked() -> None:
    data = _data(right_input="recon", recon_history=2, num_bins=3, window_ms=20.0)
    samples = GeneratedSamples(data, left_channels=3, with_ground_truth=False, seed=0, length=4)
    item = samples[0]
    assert set(item) == {"left", "right_voxel", "right_voxel_history", "sequence", "frame_index"}
    assert item["left"].shape == (3, 24, 40)
    assert item["right_voxel"].shape == (3, 24, 40)
    assert item["right_voxel_history"].shape == (2, 3, 24, 40)
    assert item["right_voxel"].abs().sum() > 0, "the right image moved: events fired"
    labelled = GeneratedSamples(data, left_channels=3, with_ground_truth=True, seed=0, length=4)
    assert torch.equal(labelled[0]["right_voxel"], item["right_voxel"])
    assert "disparity_left" in labelled[0]


def test_config_needs_one_source_and_a_crop() -> None:
    with pytest.raises(ConfigError, match="data.train_dir .a folder., data.generator, or both"):
        from_dict(DataConfig, {"right_input": "gray"})
    with pytest.raises(ConfigError, match="generator_fraction"):
        from_dict(
            DataConfig,
            {"train_dir": "x", "generator": "natural", "crop": (8, 8), "generator_fraction": 0},
        )
    with pytest.raises(ConfigError, match="data.crop"):
        from_dict(DataConfig, {"generator": "natural"})
    with pytest.raises(ConfigError, match="generator"):
        from_dict(DataConfig, {"generator": "clouds", "crop": (8, 8)})


@pytest.mark.parametrize(
    "mode,right,loss_recon",
    [("supervised", "gray", None), ("self_supervised", "voxel", None)]
    + [("self_supervised", "voxel", "firenet")],
)
def test_a_short_run_on_generated_pairs(
    tmp_path: Path, monkeypatch, mode: str, right: str, loss_recon: str | None
) -> None:
    from evstereo.train import loop, train

    images = []

    def recorded(view, batch):
        images.append(real_loss_image(view, batch))
        return images[-1]

    real_loss_image = loop.loss_image
    monkeypatch.setattr(loop, "loss_image", recorded)
    loss_data = {} if loss_recon is None else {"loss_recon": loss_recon, "loss_recon_history": 1}
    config = from_dict(
        TrainConfig,
        {
            "mode": mode,
            "data": {
                "generator": "natural",
                "generator_val_samples": 2,
                "right_input": right,
                "crop": (32, 48),
                "batch_size": 2,
                **loss_data,
            },
            "model": {
                "name": "aanet",
                "max_disp_px": 16,
                "stem_width": 4,
                "widths": [4, 4, 4],
                "feature_width": 4,
                "refinement_scales": [2],
                "refinement_width": 4,
                "aanet": {"num_fusions": 1, "num_deformable": 0},
                "left_modality": {"kind": "image", "channels": 1},
                "right_modality": {"kind": "image", "channels": 1}
                if right == "gray"
                else {"kind": "voxel", "channels": 5},
            },
            "steps": 2,
            "eval_every": 2,
            "checkpoint_every": 2,
            "log_every": 1,
            "device": "cpu",
            "threads": 1,
            "tensorboard": False,
            "progress": False,
        },
    )
    result = train(config, run_dir=tmp_path / "run")
    assert result.steps == 2 and result.weights.is_file()
    assert 0 <= result.metrics["epe"] < 16 and result.metrics["n_valid"] > 0
    if loss_recon is None:
        assert images == [], "no reconstruction for the losses unless asked"
    else:
        assert [tuple(i.shape) for i in images] == [(2, 1, 32, 48)] * 2
        assert all(not i.requires_grad and torch.isfinite(i).all() for i in images)


def test_loss_recon_needs_a_voxel_net_a_learned_reconstructor_and_self_supervision() -> None:
    base = {"generator": "natural", "crop": (8, 8), "right_input": "voxel"}
    config = from_dict(DataConfig, {**base, "loss_recon": "firenet", "loss_recon_history": 3})
    assert config.history_windows == 3 and config.recon_history == 0
    with pytest.raises(ConfigError, match="needs data.right_input 'voxel'"):
        from_dict(DataConfig, {**base, "right_input": "recon", "loss_recon": "firenet"})
    with pytest.raises(ConfigError, match="one of \\['e2vid', 'firenet'\\]"):
        from_dict(DataConfig, {**base, "loss_recon": "filter"})
    with pytest.raises(ConfigError, match="loss_recon_history must be >= 0 and needs"):
        from_dict(DataConfig, {**base, "loss_recon_history": 2})
    with pytest.raises(ConfigError, match="mode 'supervised' has none"):
        from_dict(
            TrainConfig,
            {"data": {**base, "loss_recon": "firenet"}, "init_from": {"path": "w.safetensors"}},
        )


def test_mixed_samples_draw_each_source_by_the_seed(tiny_data: Path) -> None:
    """With a folder and the generator, each item's source follows from its seed tuple, about
    ``generator_fraction`` of them generated, and both give the same keys."""
    from evstereo.train.data import MixedSamples, TrainSamples

    data = from_dict(
        DataConfig,
        {
            "train_dir": str(tiny_data),
            "generator": "natural",
            "generator_fraction": 0.5,
            "right_input": "gray",
            "crop": (24, 40),
        },
    )
    folder = TrainSamples(tiny_data, data, left_channels=1, with_ground_truth=True, crop=data.crop)
    generated = GeneratedSamples(
        data, left_channels=1, with_ground_truth=True, seed=0, length=6, max_disp_px=16
    )
    mixed = MixedSamples(folder, generated, data.generator_fraction)
    assert len(mixed) == len(folder) == 6
    items = [mixed[(k % 6, (0, 0, 0, k))] for k in range(40)]
    sources = [item["sequence"] == "natural" for item in items]
    assert 10 <= sum(sources) <= 30
    assert all(list(item) == list(items[0]) for item in items)
    assert all(item["left"].shape == (1, 24, 40) for item in items)
    again = mixed[(1, (0, 0, 0, 7))]
    assert torch.equal(again["left"], items[7]["left"])
