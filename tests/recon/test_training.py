"""Tests of the reconstruction trainer: data clips, a few steps lower the loss, exact resume,
the NaN guard, and the exported weights."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from evstereo.errors import ConfigError, TrainingError
from evstereo.recon.data import ClipSampler, ClipSpec, load_sequences, window_voxel
from evstereo.recon.training import ReconTrainConfig, train_recon
from evstereo.recon.weights import load_weights, read_card
from tests.recon.tiny_sets import HEIGHT, WIDTH, write_tiny_set

FRAMES = 7


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory) -> Path:
    return write_tiny_set(
        tmp_path_factory.mktemp("recon") / "tiny",
        frames=FRAMES,
        events_per_sequence=3000,
        moving_bar=True,
    )


def tiny_config(data: Path, **changes) -> ReconTrainConfig:
    fields = dict(
        name="tiny",
        model="configs/recon/firenet.yaml",
        model_overrides=("base_channels=4",),
        train_dirs=(str(data),),
        val_dir=None,
        crop=(8, 16),
        frame_strides=(1, 2),
        batch_size=2,
        chunk_length=2,
        chunks_per_clip=2,
        steps=4,
        lr=1e-2,
        checkpoint_every=2,
        log_every=1,
        threads=1,
    )
    fields.update(changes)
    return ReconTrainConfig(**fields)


def test_sequences_and_voxels(tiny_set):
    seqs = load_sequences(tiny_set)
    assert [s.name for s in seqs] == ["tiny/seq_00000", "tiny/seq_00001"]
    seq = seqs[0]
    assert seq.targets.shape == (FRAMES, HEIGHT, WIDTH) and seq.targets.dtype == np.float32
    assert seq.window_start_us(0, 1) == 0
    assert seq.window_start_us(3, 2) == seq.frame_t_us[1]
    voxel = window_voxel(seq.events, 0, int(seq.frame_t_us[0]), 5)
    assert voxel.shape == (5, HEIGHT, WIDTH)
    nonzero = voxel[voxel != 0]
    assert abs(nonzero.mean()) < 1e-4 and abs(nonzero.std() - 1) < 1e-3
    assert not window_voxel(seq.events, 5, 5, 5).any()


def test_clip_sampler_is_reproducible_and_cropped(tiny_set):
    seqs = load_sequences(tiny_set)
    spec = ClipSpec(frames=3, num_bins=5, crop=(8, 16), strides=(1, 3), voxel_scale=(0.5, 2.0))
    sampler = ClipSampler(seqs, spec, seed=7)
    voxels, targets = sampler.batch(3, 2)
    assert voxels.shape == (2, 3, 5, 8, 16) and targets.shape == (2, 3, 1, 8, 16)
    again, again_t = ClipSampler(seqs, spec, seed=7).batch(3, 2)
    assert torch.equal(voxels, again) and torch.equal(targets, again_t)
    other, _ = sampler.batch(4, 2)
    assert not torch.equal(voxels, other)
    assert float(targets.min()) >= 0.0 and float(targets.max()) <= 1.0


def test_clip_sampler_rejects_long_clips_and_big_crops(tiny_set):
    seqs = load_sequences(tiny_set)
    with pytest.raises(ConfigError, match="no sequence has 20 targets"):
        ClipSampler(seqs, ClipSpec(frames=20, num_bins=5), seed=0)
    with pytest.raises(ConfigError, match="larger than the frames"):
        ClipSampler(seqs, ClipSpec(frames=2, num_bins=5, crop=(64, 64)), seed=0)


def test_config_checks():
    with pytest.raises(ConfigError, match="multiple of chunks_per_clip"):
        ReconTrainConfig(train_dirs=("x",), checkpoint_every=3, chunks_per_clip=2)
    with pytest.raises(ConfigError, match="train_dirs"):
        ReconTrainConfig()


def _fixed_batch_loss(net, data: Path) -> float:
    from evstereo.recon.losses import reconstruction_loss

    spec = ClipSpec(frames=4, num_bins=5, crop=None, strides=(1,), hflip=False, vflip=False)
    voxels, targets = ClipSampler(load_sequences(data), spec, seed=99).batch(0, 2)
    state, images = None, []
    with torch.no_grad():
        for k in range(voxels.shape[1]):
            image, state = net(voxels[:, k], state)
            images.append(image)
    return float(reconstruction_loss(torch.stack(images, 1), targets)["total"])


def test_a_few_steps_lower_the_loss(tiny_set, tmp_path, one_thread):
    from evstereo.recon.registry import build_net

    cfg = tiny_config(tiny_set, steps=16, checkpoint_every=8, seed=3)
    torch.manual_seed(cfg.seed)  # the trainer seeds the same way before building the net
    before = _fixed_batch_loss(build_net(load_weights_free_config(cfg)), tiny_set)
    result = train_recon(cfg, run_dir=tmp_path / "run", progress=False)
    after = _fixed_batch_loss(load_weights(result.weights), tiny_set)
    assert result.steps == 16 and result.weights == tmp_path / "run" / "model.safetensors"
    assert after < 0.8 * before, (before, after)
    records = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").open()]
    assert [r["step"] for r in records] == list(range(1, 17))
    assert {"l1", "ssim", "temporal", "total", "lr", "grad_norm"} <= set(records[0])
    assert any((tmp_path / "run" / "tb").iterdir())


def load_weights_free_config(cfg: ReconTrainConfig):
    from evstereo.recon.training import model_config

    return model_config(cfg)


def test_resume_equals_uninterrupted(tiny_set, tmp_path):
    cfg = tiny_config(tiny_set, steps=6, checkpoint_every=2)
    full = train_recon(cfg, run_dir=tmp_path / "full", progress=False)
    part = train_recon(cfg, run_dir=tmp_path / "part", progress=False, stop_at_step=4)
    assert part.steps == 4 and part.weights is None
    resumed = train_recon(None, run_dir=tmp_path / "part", resume=True, progress=False)
    assert resumed.resumed_from == 4 and resumed.steps == 6
    a = load_weights(full.weights).state_dict()
    b = load_weights(resumed.weights).state_dict()
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert full.last_loss == resumed.last_loss

    def losses(run: str) -> list[float]:
        lines = (tmp_path / run / "metrics.jsonl").read_text().splitlines()
        return [json.loads(line)["total"] for line in lines]

    assert losses("full") == losses("part")


def test_existing_checkpoint_needs_resume(tiny_set, tmp_path):
    cfg = tiny_config(tiny_set, steps=2)
    train_recon(cfg, run_dir=tmp_path / "run", progress=False)
    with pytest.raises(TrainingError, match="already holds a checkpoint"):
        train_recon(cfg, run_dir=tmp_path / "run", progress=False)
    with pytest.raises(TrainingError, match="does not exist"):
        train_recon(cfg, run_dir=tmp_path / "none", resume=True, progress=False)


def test_nan_guard_keeps_the_last_good_checkpoint(tiny_set, tmp_path, monkeypatch):
    import evstereo.recon.training as training
    from evstereo.runs.checkpoint import load_checkpoint

    real = training.reconstruction_loss
    calls = {"n": 0}

    def poisoned(*args, **kwargs):
        calls["n"] += 1
        terms = real(*args, **kwargs)
        if calls["n"] == 3:
            terms["total"] = terms["total"] * float("nan")
        return terms

    monkeypatch.setattr(training, "reconstruction_loss", poisoned)
    cfg = tiny_config(tiny_set, steps=6, checkpoint_every=2)
    with pytest.raises(TrainingError, match=r"nan at step 3.*last good checkpoint \(step 2\)"):
        train_recon(cfg, run_dir=tmp_path / "run", progress=False)
    state = load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert state["step"] == 2
    assert all(torch.isfinite(v).all() for v in state["model"].values())
    assert not (tmp_path / "run" / "model.safetensors").exists()


def test_export_writes_weights_and_card(tiny_set, tmp_path):
    export = tmp_path / "shipped" / "recon-firenet.safetensors"
    cfg = tiny_config(tiny_set, steps=2, val_dir=str(tiny_set), export=str(export))
    result = train_recon(cfg, run_dir=tmp_path / "run", command="evstereo train-recon x")
    card = read_card(export)
    assert card["command"] == "evstereo train-recon x" and card["seed"] == 0
    assert card["architecture"]["arch"] == "firenet" and card["architecture"]["base_channels"] == 4
    assert card["data"]["train_dirs"] == [str(tiny_set)]
    assert 0 <= card["metrics"]["ssim"] <= 1 and card["metrics"]["frames"] == 2 * FRAMES
    assert result.metrics["ssim"] == card["metrics"]["ssim"]
    assert load_weights(export).num_parameters() == card["parameters"]
