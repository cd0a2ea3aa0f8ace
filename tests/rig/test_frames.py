"""Frames with exposures and the events of each frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from evstereo.errors import EventsError, FormatError, ShapeError
from evstereo.events import Events
from evstereo.rig import (
    Frames,
    events_before,
    events_between,
    events_during_exposure,
    read_frames,
    read_timestamps,
)


@pytest.fixture
def stream() -> Events:
    t = np.arange(0, 10_000, 10)  # one event every 10 us, 0..9990
    n = len(t)
    return Events(x=np.zeros(n), y=np.zeros(n), t=t, p=np.ones(n), height=1, width=1)


def test_exposure_slices_first_last_and_views(stream):
    frames = Frames(t_start_us=[0, 2000, 9000], t_end_us=[500, 2600, 10_000])
    first = events_during_exposure(stream, frames, 0)
    assert first.t[0] == 0 and first.t[-1] == 490 and len(first) == 50
    last = events_during_exposure(stream, frames, -1)
    assert last.t[0] == 9000 and last.t[-1] == 9990
    assert np.shares_memory(first.t, stream.t)  # a view, not a copy
    with pytest.raises(EventsError, match="frame index 3 out of range for 3 frames"):
        events_during_exposure(stream, frames, 3)


def test_between_uses_mid_exposure_and_rejects_last(stream):
    frames = Frames(t_start_us=[0, 2000, 9000], t_end_us=[500, 2600, 10_000])
    np.testing.assert_array_equal(frames.t_us, [250, 2300, 9500])
    between = events_between(stream, frames, 0)
    assert between.t[0] == 250 and between.t[-1] == 2290
    assert events_between(stream, frames, -1).t[0] == 2300
    with pytest.raises(EventsError, match="out of range for 2 frames"):
        events_between(stream, frames, 2)
    with pytest.raises(EventsError, match="at least two frames"):
        events_between(stream, Frames([0], [1]), 0)


def test_empty_slices_and_window_before(stream):
    frames = Frames(t_start_us=[20_000, 30_000], t_end_us=[20_000, 31_000])
    assert len(events_during_exposure(stream, frames, 0)) == 0
    assert len(events_between(stream, frames, 0)) == 0
    before = events_before(stream, 1000, 100)
    assert before.t.tolist() == list(range(900, 1000, 10))
    assert len(events_before(stream, 0, 500)) == 0
    with pytest.raises(EventsError, match="window_us"):
        events_before(stream, 10, -1)


def test_overlapping_exposures_share_events(stream):
    frames = Frames(t_start_us=[0, 300], t_end_us=[1000, 1300])
    a, b = events_during_exposure(stream, frames, 0), events_during_exposure(stream, frames, 1)
    shared = np.intersect1d(a.t, b.t)
    assert shared[0] == 300 and shared[-1] == 990 and len(shared) == 70


def test_validation():
    with pytest.raises(EventsError, match="ends at 5 us before it starts at 10 us"):
        Frames([10], [5])
    with pytest.raises(EventsError, match="must be sorted"):
        Frames([10, 5], [11, 6])
    with pytest.raises(ShapeError, match="differ in length"):
        Frames([1, 2], [3])
    with pytest.raises(ShapeError, match="3 images for 2 timestamps"):
        Frames([1, 2], [3, 4], images=[np.zeros((2, 2))] * 3)
    with pytest.raises(ShapeError, match="timestamps only"):
        Frames([1], [2]).image(0)
    frames = Frames.from_timestamps([100, 200], exposure_us=[20, 40])
    np.testing.assert_array_equal(frames.t_start_us, [90, 180])
    np.testing.assert_array_equal(frames.shifted(-50).t_us, [50, 150])


def test_read_frames_folder_and_timestamps(tmp_path):
    folder = tmp_path / "left"
    folder.mkdir()
    for i in range(3):
        cv2.imwrite(str(folder / f"{i:06d}.png"), np.full((4, 5), 60 * i, np.uint8))
    (folder / "timestamps.txt").write_text("# t_us\n1000\n2000\n3000\n")
    frames = read_frames(folder, exposure_us=100)
    assert len(frames) == 3 and frames.t_start_us.tolist() == [950, 1950, 2950]
    image = frames.image(2)
    assert image.shape == (4, 5) and image.dtype == np.float32
    assert image[0, 0] == pytest.approx(120 / 255)
    (folder / "exposure_timestamps_left.txt").write_text(
        "# start, end\n900, 1100\n1900, 2100\n2900, 3100\n"
    )
    assert read_frames(folder).t_end_us.tolist() == [1100, 2100, 3100]
    seconds = tmp_path / "t.txt"
    seconds.write_text("0.5\n0.75\n")
    assert read_timestamps(seconds).tolist() == [500_000, 750_000]
    (folder / "timestamps.txt").write_text("1\n2\n")
    with pytest.raises(FormatError, match="3 images but 2 timestamps"):
        read_frames(folder)
