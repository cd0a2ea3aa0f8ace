"""Training data: the resumable sharded sampler, deterministic crops, no ground truth leaks."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.data.synthetic import GROUND_TRUTH_KEYS
from evstereo.errors import ConfigError, TrainingError
from evstereo.train.config import DataConfig
from evstereo.train.data import (
    StepSampler,
    TrainSamples,
    check_no_ground_truth,
    make_train_loader,
    to_gray,
)

pytestmark = pytest.mark.usefixtures("one_thread")


@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(1, 30),
    batch=st.integers(1, 4),
    world=st.integers(1, 3),
    start=st.integers(0, 20),
    seed=st.integers(0, 2**16),
)
def test_sampler_batch_depends_on_its_index_only(n, batch, world, start, seed):
    if -(-n // world) < batch:
        with pytest.raises(ConfigError, match="batch_size"):
            StepSampler(n, batch, seed=seed, world_size=world)
        return
    fresh = StepSampler(n, batch, seed=seed, world_size=world)
    straight = [b for _, b in zip(range(start + 3), fresh, strict=False)]
    resumed = StepSampler(n, batch, seed=seed, world_size=world, start_batch=start)
    again = [b for _, b in zip(range(3), resumed, strict=False)]
    assert again == straight[start:]
    for items in straight:
        assert len(items) == batch and all(0 <= i < n for i, _ in items)


def test_sampler_epochs_permute_and_ranks_are_disjoint():
    n, batch, world = 12, 3, 2
    shards = [StepSampler(n, batch, seed=3, rank=r, world_size=world) for r in range(world)]
    per_epoch = shards[0].batches_per_epoch
    assert per_epoch == 2
    seen = [{i for k in range(per_epoch) for i, _ in s.batch(k)} for s in shards]
    assert seen[0].isdisjoint(seen[1]) and seen[0] | seen[1] == set(range(n))
    first = [i for k in range(per_epoch) for i, _ in shards[0].batch(k)]
    second = [i for k in range(per_epoch, 2 * per_epoch) for i, _ in shards[0].batch(k)]
    assert first != second  # a new permutation every epoch
    crop_seeds = {seed for k in range(2 * per_epoch) for _, seed in shards[0].batch(k)}
    assert len(crop_seeds) == 2 * per_epoch * batch


def test_to_gray_weights():
    rgb = torch.zeros(3, 2, 2)
    rgb[1] = 1.0
    assert torch.allclose(to_gray(rgb), torch.full((1, 2, 2), 0.587))


def test_samples_crop_deterministically_and_hold_no_ground_truth(tiny_data):
    data = DataConfig(train_dir=tiny_data, right_input="voxel", crop=(16, 24))
    samples = TrainSamples(
        tiny_data, data, left_channels=3, with_ground_truth=False, crop=data.crop
    )
    assert len(samples) == 6
    a, b = samples[(1, (0, 0, 0, 5))], samples[(1, (0, 0, 0, 5))]
    assert a["left"].shape == (3, 16, 24) and a["right_voxel"].shape == (5, 16, 24)
    assert torch.equal(a["left"], b["left"]) and torch.equal(a["right_voxel"], b["right_voxel"])
    assert not set(a) & set(GROUND_TRUTH_KEYS)
    full = samples[1]
    assert full["left"].shape == (3, 32, 48)
    # the crop is a window of the full frame
    windows = full["left"].unfold(1, 16, 1).unfold(2, 24, 1)  # (3, 17, 25, 16, 24)
    match = (windows == a["left"][:, None, None]).flatten(3).all(-1).all(0)
    assert match.any()


def test_samples_with_ground_truth_and_gray_left(tiny_data):
    data = DataConfig(train_dir=tiny_data, right_input="gray")
    samples = TrainSamples(tiny_data, data, left_channels=1, with_ground_truth=True, crop=None)
    s = samples[0]
    assert s["left"].shape == (1, 32, 48) and s["right_gray"].shape == (1, 32, 48)
    assert s["disparity_left"].shape == (1, 32, 48) and "right_voxel" not in s
    finite = s["disparity_left"][torch.isfinite(s["disparity_left"])]
    assert finite.numel() > 0 and float(finite.min()) >= 0


def test_bad_data_choices(tiny_data):
    with pytest.raises(ConfigError, match="larger than the frames"):
        data = DataConfig(train_dir=tiny_data, crop=(64, 64))
        TrainSamples(tiny_data, data, left_channels=1, with_ground_truth=True, crop=data.crop)
    with pytest.raises(ConfigError, match="ground truth"):
        data = DataConfig(train_dir=tiny_data, right_input="gray")
        TrainSamples(tiny_data, data, left_channels=1, with_ground_truth=False, crop=None)


def test_loader_batches_and_the_ground_truth_check(tiny_data):
    data = DataConfig(train_dir=tiny_data, right_input="voxel", crop=(32, 32), batch_size=2)
    samples = TrainSamples(tiny_data, data, left_channels=1, with_ground_truth=False, crop=(32, 32))
    loader = make_train_loader(samples, StepSampler(len(samples), 2, seed=0), workers=0)
    batch = next(iter(loader))
    assert batch["left"].shape == (2, 1, 32, 32) and batch["right_voxel"].shape == (2, 5, 32, 32)
    check_no_ground_truth(batch)
    with pytest.raises(TrainingError, match="disparity_left"):
        check_no_ground_truth({**batch, "disparity_left": torch.zeros(1)})
    assert np.isfinite(batch["right_voxel"].numpy()).all()
