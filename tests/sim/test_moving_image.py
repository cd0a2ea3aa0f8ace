"""Tests of events from a still image moving along a trajectory."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, ShapeError
from evstereo.sim.moving_image import (
    MOTIONS,
    blurred_along,
    events_of_moving_image,
    moving_frames,
    trajectory,
    warp_image,
)


@pytest.mark.parametrize("motion", MOTIONS)
def test_trajectory_ends_at_the_pose_with_small_steps(motion: str) -> None:
    path = trajectory(motion, 40, 60, duration_ms=100.0, max_step_px=0.3, seed=3)
    assert path.t_us[0] == 0 and path.t_us[-1] == 100_000
    assert np.all(np.diff(path.t_us) > 0)
    assert (path.dx[-1], path.dy[-1], path.zoom[-1]) == (0.0, 0.0, 1.0)
    half_diagonal = 0.5 * np.hypot(40, 60)
    step = np.hypot(np.diff(path.dx), np.diff(path.dy)) + np.abs(np.diff(path.zoom)) * half_diagonal
    assert step.max() <= 0.3 + 1e-9
    assert np.abs(path.dx).max() + np.abs(path.dy).max() + np.abs(path.zoom - 1).max() > 0.01


def test_pan_moves_horizontally_at_its_speed() -> None:
    path = trajectory("pan", 10, 200, duration_ms=200.0, speed=0.5)
    assert path.dx[0] == pytest.approx(0.5 * 200 * 0.2)
    assert np.all(path.dy == 0) and np.all(path.zoom == 1)


def test_bad_motion_and_values() -> None:
    with pytest.raises(ConfigError, match="unknown motion 'spin'"):
        trajectory("spin", 10, 10)
    with pytest.raises(ConfigError, match="must be > 0"):
        trajectory("pan", 10, 10, duration_ms=0)


@settings(max_examples=25, deadline=None)
@given(dx=st.integers(-5, 5), dy=st.integers(-5, 5))
def test_warp_by_whole_pixels_shifts_content(dx: int, dy: int) -> None:
    image = np.random.default_rng(0).random((24, 30), dtype=np.float32)
    out = warp_image(image, dx, dy)
    inner = out[6:-6, 6:-6]
    np.testing.assert_allclose(inner, image[6 - dy : 18 - dy, 6 - dx : 24 - dx], atol=1e-5)


def test_events_of_a_pan_have_the_image_size_and_time_range() -> None:
    rng = np.random.default_rng(1)
    image = np.clip(rng.random((32, 48, 3)), 0, 1).astype(np.float32)
    path = trajectory("pan", 32, 48, duration_ms=50.0)
    frames = moving_frames(image, path)
    np.testing.assert_array_equal(frames[-1], image)
    events = events_of_moving_image(image, path, seed=2)
    assert events.sensor_size == (32, 48)
    assert len(events) > 100
    assert events.t.min() >= 0 and events.t.max() <= 50_000
    again = events_of_moving_image(image, path, seed=2)
    np.testing.assert_array_equal(events.t, again.t)
    with pytest.raises(ShapeError):
        events_of_moving_image(image[..., :2], path)


def test_still_image_gives_no_events_on_clean_preset() -> None:
    image = np.full((16, 16), 0.5, np.float32)
    events = events_of_moving_image(image, trajectory("pan", 16, 16, duration_ms=20.0))
    assert len(events) == 0


def test_blur_along_a_pan_averages_poses() -> None:
    image = np.zeros((8, 40), np.float32)
    image[:, 20] = 1.0
    path = trajectory("pan", 8, 40, duration_ms=100.0, speed=1.0)  # 4 px over the duration
    blurred = blurred_along(image, path, 0, 100_001)
    row = blurred[4]
    assert row.max() < 0.9  # the line is spread out
    assert np.count_nonzero(row > 0.05) >= 4
    with pytest.raises(ConfigError, match="no pose"):
        blurred_along(image, path, 200_000, 300_000)
