"""Tests of the real-image benchmark's cases and the Middlebury reader."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from evstereo.data.middlebury import detect_layout, read_middlebury, rescale_pair
from evstereo.errors import ConfigError, FormatError
from evstereo.eval.real_cases import build_case, case_seed, iter_cases


def _write_scene(folder: Path, height: int = 40, width: int = 60) -> None:
    folder.mkdir(parents=True)
    rng = np.random.default_rng(0)
    left = (rng.random((height, width, 3)) * 255).astype(np.uint8)
    cv2.imwrite(str(folder / "im2.png"), left)
    cv2.imwrite(str(folder / "im6.png"), np.roll(left, -3, axis=1))
    disparity = np.full((height, width), 12, np.uint8)  # 3 px
    disparity[:2] = 0
    cv2.imwrite(str(folder / "disp2.png"), disparity)


def test_read_and_rescale_a_written_scene(tmp_path: Path) -> None:
    _write_scene(tmp_path / "scene")
    assert detect_layout(tmp_path / "scene") == "middlebury2003"
    pair = read_middlebury(tmp_path / "scene")
    assert pair.left.shape == (40, 60, 3) and pair.left.dtype == np.float32
    assert np.isnan(pair.disparity_left[:2]).all()
    assert np.nanmax(pair.disparity_left) == 3.0
    half = rescale_pair(pair, 0.5)
    assert half.shape == (20, 30)
    assert np.nanmax(half.disparity_left) == pytest.approx(1.5)
    with pytest.raises(ConfigError, match="too small"):
        rescale_pair(pair, 0.05)


def test_not_a_scene_folder(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="not a Middlebury scene folder"):
        read_middlebury(tmp_path)
    with pytest.raises(ConfigError, match="no Middlebury scene folder"):
        next(iter_cases(tmp_path))


def test_case_of_a_written_scene(tmp_path: Path) -> None:
    _write_scene(tmp_path / "scene")
    case = build_case(tmp_path / "scene", "jitter", "noisy", 1.0, duration_ms=60.0)
    assert case.name == "scene/jitter/noisy/40x60"
    assert case.events.sensor_size == (40, 60)
    assert case.t_end_us == 60_001 and case.events.t.max() < case.t_end_us
    assert len(case.events) > 0
    assert case_seed("a", "pan", "clean", 1.0) != case_seed("a", "pan", "noisy", 1.0)


def test_shared_scenes_read_with_their_disparity_ranges(shared_data: Path) -> None:
    cones = read_middlebury(shared_data / "stereo" / "middlebury2003-cones")
    assert cones.shape == (375, 450)
    assert 50 < cones.max_disparity_px <= 64
    assert cones.disparity_right is not None
    tsukuba = read_middlebury(shared_data / "stereo" / "middlebury-tsukuba")
    assert tsukuba.shape == (288, 384) and 10 < tsukuba.max_disparity_px <= 16
