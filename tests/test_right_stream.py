"""RightStream: a reconstruction front end stepped through a recording, its state carried from
frame to frame (evstereo.inputs.stream), and ``predict_recording(stream=True)``."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, EmptyWindowError
from evstereo.events.representations import to_voxel_grid
from evstereo.inputs import RightStream
from evstereo.pipeline import StereoPipeline
from evstereo.recon import build as build_recon
from evstereo.recording import FolderRecording, predict_recording
from evstereo.stereo import Modality
from evstereo.testing import random_events
from tests.test_pipeline import H, W, save_run
from tests.test_recording import FRAME_T, write_recording
from tests.test_recording import H as REC_H
from tests.test_recording import W as REC_W

pytestmark = pytest.mark.usefixtures("one_thread")

WINDOW_US = 20_000


@pytest.fixture(scope="module")
def pipe(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stream_run")
    data = {"right_input": "recon", "recon": "filter", "window_ms": 20, "recon_history": 3}
    save_run(folder, Modality("recon", 1), data)
    return StereoPipeline.load(folder)


def test_the_first_frame_is_the_per_frame_input(pipe, rng):
    events = random_events(rng, 4000, H, W, span_us=100_000)
    stream = RightStream(pipe.front_end)
    image = stream.right_at(events, t_end_us=100_000)
    assert torch.equal(image, pipe.front_end.right_of_events(events, t_end_us=100_000))
    assert (stream.steps, stream.restarts) == (4, 1)


def test_later_frames_step_only_through_the_gap(pipe, rng):
    events = random_events(rng, 8000, H, W, span_us=200_000)
    stream = RightStream(pipe.front_end)
    stream.right_at(events, t_end_us=100_000)
    assert stream.windows_since(115_000) == (False, [(100_000, 115_000)])
    assert stream.windows_since(130_000) == (False, [(100_000, 115_000), (115_000, 130_000)])
    assert stream.windows_since(140_000) == (False, [(100_000, 120_000), (120_000, 140_000)])
    image = stream.right_at(events, t_end_us=140_000)
    assert (stream.steps, stream.restarts) == (6, 1)
    # the same as stepping a fresh reconstructor through the four history windows, then the
    # two halves of the gap
    rec, bins = build_recon("filter"), pipe.inputs.num_bins
    edges = [20_000, 40_000, 60_000, 80_000, 100_000, 120_000, 140_000]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        voxel = to_voxel_grid(events.window(a, b), bins, True, t_start_us=a, t_end_us=b)
        expected = rec.step(torch.from_numpy(voxel)[None], duration_us=float(b - a))
    assert torch.allclose(image, expected, atol=1e-6)
    # and not the per-frame input: the state remembers more than the history windows
    assert not torch.allclose(image, pipe.front_end.right_of_events(events, t_end_us=140_000))


def test_a_long_gap_or_a_step_back_restarts(pipe, rng):
    events = random_events(rng, 8000, H, W, span_us=400_000)
    stream = RightStream(pipe.front_end)
    stream.right_at(events, t_end_us=100_000)
    span = 4 * WINDOW_US
    assert stream.windows_since(100_000 + span)[0] is False
    restart, windows = stream.windows_since(100_000 + span + 1)
    assert restart and len(windows) == 4 and windows[-1] == (160_001, 180_001)
    assert stream.windows_since(100_000)[0] is True
    assert stream.windows_since(90_000)[0] is True
    image = stream.right_at(events, t_end_us=300_000)
    assert stream.restarts == 2
    assert torch.equal(image, pipe.front_end.right_of_events(events, t_end_us=300_000))


def test_an_empty_frame_window_raises_but_the_state_advances(pipe, rng):
    events = random_events(rng, 2000, H, W, span_us=80_000)
    stream = RightStream(pipe.front_end)
    stream.right_at(events, t_end_us=80_000)
    with pytest.raises(EmptyWindowError, match=r"no events in the window \[90000, 110000\)"):
        stream.right_at(events, t_end_us=110_000)
    assert stream.steps == 6 and stream.windows_since(130_000) == (False, [(110_000, 130_000)])


def test_a_model_without_a_reconstructor_cannot_stream(tmp_path):
    save_run(
        tmp_path, Modality("voxel", 3), {"right_input": "voxel", "num_bins": 3, "window_ms": 20}
    )
    with pytest.raises(ConfigError, match="this model's right input is 'voxel'"):
        RightStream(StereoPipeline.load(tmp_path).front_end)


@settings(max_examples=60, deadline=None)
@given(
    t_prev=st.integers(0, 10**9),
    gap=st.integers(1, 4 * WINDOW_US),
)
def test_the_gap_windows_tile_it_and_none_is_longer_than_the_window(pipe, t_prev, gap):
    stream = RightStream(pipe.front_end)
    stream._t_prev = t_prev  # as after a frame at t_prev, without reconstructing one
    restart, windows = stream.windows_since(t_prev + gap)
    assert not restart
    assert windows[0][0] == t_prev and windows[-1][1] == t_prev + gap
    assert all(a < b and b - a <= WINDOW_US for a, b in windows)
    assert all(w[1] == v[0] for w, v in zip(windows[:-1], windows[1:], strict=True))
    assert len(windows) == -(-gap // WINDOW_US)


def test_predict_recording_streams(pipe, tmp_path, rng):
    left, events = write_recording(tmp_path, rng)
    recording = FolderRecording(left, None, events)
    per_frame = predict_recording(pipe, recording, tmp_path / "a", disparity_format="npy")
    streamed = predict_recording(
        pipe, recording, tmp_path / "b", disparity_format="npy", stream=True
    )
    a = [np.load(p) for p in per_frame.files]
    b = [np.load(p) for p in streamed.files]
    assert len(a) == len(b) == len(FRAME_T)
    assert np.array_equal(a[0], b[0])  # the first frame starts from the initial state
    assert all(x.shape == (REC_H, REC_W) and np.isfinite(x).all() for x in b)
    assert not all(np.array_equal(x, y) for x, y in zip(a[1:], b[1:], strict=True))


def test_predict_recording_stream_needs_a_reconstructor(tmp_path, rng):
    run = tmp_path / "run"
    save_run(run, Modality("voxel", 3), {"right_input": "voxel", "num_bins": 3, "window_ms": 20})
    left, events = write_recording(tmp_path, rng)
    with pytest.raises(ConfigError, match="has no reconstructor and already reads one window"):
        predict_recording(
            StereoPipeline.load(run),
            FolderRecording(left, None, events),
            tmp_path / "o",
            stream=True,
        )
    assert not (tmp_path / "o").exists()
