"""SyntheticStereo: round trip of generated files, ground-truth switch, collate, errors."""

from __future__ import annotations

import dataclasses
import json

import h5py
import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evstereo.data import SyntheticStereo, collate
from evstereo.errors import FormatError
from evstereo.events import Events
from evstereo.sim.dataset import Sequence, SimConfig, generate_dataset, write_sequence

TINY = SimConfig(
    name="tiny",
    family="pretrain",
    height=20,
    width=26,
    sequences=2,
    frames=3,
    fps=50.0,
    exposure_ms=6.0,
    lead_ms=20.0,
    supersample=1,
    right_supersample=1,
    seed=3,
    preview=False,
)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    generate_dataset(TINY, out)
    return out


def test_samples_round_trip_with_ground_truth(root):
    ds = SyntheticStereo(root, num_bins=4, window_ms=20)
    assert len(ds) == 6
    sample = ds[4]
    assert sample["sequence"] == "seq_00001" and sample["frame_index"] == 1
    assert sample["t_us"] == 40_000
    assert sample["left"].shape == sample["left_blurred"].shape == (3, 20, 26)
    assert (
        sample["left"].dtype == torch.float32
        and 0 <= sample["left"].min() <= sample["left"].max() <= 1
    )
    assert sample["right_voxel"].shape == (4, 20, 26)
    for key in ("disparity_left", "disparity_right", "right_gray"):
        assert sample[key].shape == (1, 20, 26) and sample[key].dtype == torch.float32
    with h5py.File(root / "seq_00001.h5", "r") as f:
        assert np.array_equal(sample["disparity_left"][0].numpy(), f["disparity/left"][1])
        assert np.array_equal(sample["right_gray"][0].numpy(), f["right/gray"][1])
        assert np.allclose(sample["left"].numpy(), f["left/sharp"][1].transpose(2, 0, 1) / 255.0)
        t_all = f["events/t"][()].astype(np.int64)
    events = sample["right_events"]
    assert isinstance(events, Events)
    expected = int(np.sum((t_all >= 20_000) & (t_all < 40_000)))
    assert len(events) == expected
    if len(events):
        assert 20_000 <= events.t.min() and events.t.max() < 40_000
        assert sample["right_voxel"].abs().sum() > 0


def test_without_ground_truth_keys_are_absent(root):
    sample = SyntheticStereo(root, with_ground_truth=False, window_ms=20)[0]
    for key in ("disparity_left", "disparity_right", "right_gray"):
        assert key not in sample
    assert {"left", "left_blurred", "right_events", "right_voxel", "t_us"} <= set(sample)


def test_frame_and_sequence_selection(root):
    ds = SyntheticStereo(root, sequences=[1], frames=[-1], window_ms=20)
    assert len(ds) == 1 and ds[0]["sequence"] == "seq_00001" and ds[0]["frame_index"] == 2
    # a window longer than the lead time drops the first frame
    assert len(SyntheticStereo(root, window_ms=30)) == 4
    assert len(SyntheticStereo(root)) == 2  # the default 50 ms window keeps frame 2 only
    with pytest.raises(ValueError, match="sequence index 5 outside"):
        SyntheticStereo(root, sequences=[5])


def test_collate_stacks_tensors_and_lists_events(root):
    ds = SyntheticStereo(root, window_ms=20)
    batch = collate([ds[0], ds[1], ds[2]])
    assert batch["left"].shape == (3, 3, 20, 26)
    assert batch["disparity_left"].shape == (3, 1, 20, 26)
    assert batch["right_voxel"].shape == (3, 5, 20, 26)
    assert batch["t_us"].tolist() == [20_000, 40_000, 60_000]
    assert isinstance(batch["right_events"], list) and len(batch["right_events"]) == 3
    assert batch["sequence"] == ["seq_00000"] * 3
    loader = torch.utils.data.DataLoader(ds, batch_size=2, collate_fn=collate)
    assert next(iter(loader))["left"].shape == (2, 3, 20, 26)
    with pytest.raises(ValueError, match="at least one sample"):
        collate([])


def test_missing_and_corrupt_folders(tmp_path, root):
    with pytest.raises(FormatError, match="does not exist.*evstereo simulate"):
        SyntheticStereo(tmp_path / "nowhere")
    with pytest.raises(FormatError, match="has no index.json"):
        SyntheticStereo(tmp_path)
    (tmp_path / "index.json").write_text("{not json")
    with pytest.raises(FormatError, match="is not valid JSON"):
        SyntheticStereo(tmp_path)
    (tmp_path / "index.json").write_text(json.dumps({"format": "other", "sequences": []}))
    with pytest.raises(FormatError, match="expected 'evstereo-synthetic-stereo'"):
        SyntheticStereo(tmp_path)
    index = json.loads((root / "index.json").read_text())
    (tmp_path / "index.json").write_text(json.dumps(index))
    with pytest.raises(FormatError, match="seq_00000.h5 listed in index.json is missing"):
        SyntheticStereo(tmp_path)
    (tmp_path / "seq_00000.h5").write_bytes(b"not hdf5 at all")
    with pytest.raises(FormatError, match="not a readable HDF5 file"):
        SyntheticStereo(tmp_path)
    with h5py.File(tmp_path / "seq_00000.h5", "w") as f:
        f.create_dataset("frame_t_us", data=np.zeros(1, np.int64))
    with pytest.raises(FormatError, match=r"misses \['left/sharp'"):
        SyntheticStereo(tmp_path)


def _fake_sequence(events: Events, frames: int, height: int, width: int) -> Sequence:
    rng = np.random.default_rng(0)
    frame_t = 10_000 + 10_000 * np.arange(frames, dtype=np.int64)
    image = rng.random((frames, height, width, 3)).astype(np.float32)
    plane = rng.uniform(0, 20, (frames, height, width)).astype(np.float32)
    plane[:, 0, 0] = np.nan
    return Sequence(
        frame_t_us=frame_t,
        exposure_start_us=frame_t - 1000,
        exposure_end_us=frame_t + 1000,
        left_sharp=image,
        left_blurred=image[:, ::-1].copy(),
        right_gray=image[..., 0].copy(),
        disparity_left=plane,
        disparity_right=plane[:, :, ::-1].copy(),
        events=events,
        right_subframe_t_us=np.concatenate([[0], frame_t]),
        max_speed_px_s=1.0,
    )


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    n=st.integers(0, 300),
    frames=st.integers(1, 3),
    seed=st.integers(0, 2**16),
    compression=st.sampled_from(["gzip", "none"]),
)
def test_written_sequences_read_back_exactly(tmp_path_factory, n, frames, seed, compression):
    rng = np.random.default_rng(seed)
    height, width = 5, 7
    t_end = 10_000 * (frames + 1)
    events = Events(
        x=rng.integers(0, width, n),
        y=rng.integers(0, height, n),
        t=np.sort(rng.integers(0, t_end, n)),
        p=rng.choice([-1, 1], n),
        height=height,
        width=width,
    )
    sequence = _fake_sequence(events, frames, height, width)
    root = tmp_path_factory.mktemp("prop")
    config = dataclasses.replace(TINY, height=height, width=width, compression=compression)
    write_sequence(root / "seq_00000.h5", sequence, config, 0)
    (root / "index.json").write_text(
        json.dumps({"format": "evstereo-synthetic-stereo", "sequences": [{"file": "seq_00000.h5"}]})
    )
    ds = SyntheticStereo(root, window_ms=10)
    assert len(ds) == frames
    for k in range(frames):
        sample = ds[k]
        t = int(sequence.frame_t_us[k])
        assert sample["right_events"].equals(events.window(t - 10_000, t))
        assert np.array_equal(
            sample["disparity_left"][0].numpy(), sequence.disparity_left[k], equal_nan=True
        )
        assert np.array_equal(
            sample["disparity_right"][0].numpy(), sequence.disparity_right[k], equal_nan=True
        )
        assert np.array_equal(sample["right_gray"][0].numpy(), sequence.right_gray[k])
        stored = np.round(sequence.left_sharp[k] * 255).astype(np.uint8).transpose(2, 0, 1) / 255.0
        assert np.allclose(sample["left"].numpy(), stored)
        assert sample["right_voxel"].shape == (5, height, width)
