"""Motion-blur cases on the real pairs: the blur's length, the poses, the moved ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.errors import ConfigError
from evstereo.eval.real_blur import build_blur_case


@pytest.fixture(scope="module")
def case():
    from tests.conftest import SHARED_DATA

    folder = SHARED_DATA / "stereo" / "middlebury-tsukuba"
    if not folder.is_dir():
        pytest.skip(f"shared data folder {folder} is absent")
    return build_blur_case(folder, 0.25, blur_px=8.0, exposure_ms=100.0, duration_ms=150.0)


def test_blur_case_moves_both_images_by_the_asked_length(case):
    H, W = case.pair.shape
    assert (H, W) == (72, 96) and case.blurred.shape == (H, W, 3)
    assert case.motion_px == pytest.approx(8.0, abs=0.2)
    assert case.t_end_us - case.t_start_us == 100_000 and case.t_ref_us == case.t_start_us + 50_000
    assert case.events.t.min() >= 0 and case.events.t.max() < case.t_end_us
    # the exposure ends at the rectified pose: the last sharp frame is the left image
    np.testing.assert_allclose(case.sharp_at(case.t_end_us - 1), case.pair.left, atol=0.02)
    blurred_err = np.abs(case.blurred - case.sharp_at(case.t_ref_us)).mean()
    assert blurred_err > 0.01  # visibly blurred


def test_blur_case_ground_truth_moves_with_the_content(case):
    dx, dy = case.pose_at(case.t_ref_us)
    assert dx == pytest.approx(4.0, abs=0.2) and dy == 0.0
    moved = case.disparity_at(case.t_ref_us)
    shift = round(dx)
    np.testing.assert_array_equal(
        moved[:, 10 + shift : -10], case.pair.disparity_left[:, 10 : -10 - shift]
    )
    assert np.isnan(moved[:, :shift]).all()
    assert case.disparity_at(case.t_ref_us, "right") is None  # tsukuba has no right view


def test_blur_case_rejects_an_exposure_longer_than_the_path(shared_data):
    with pytest.raises(ConfigError, match="exposure_ms must be in"):
        build_blur_case(shared_data / "stereo" / "middlebury-tsukuba", 0.25, exposure_ms=400.0)


def test_content_mask_leaves_out_the_reflected_border_strip(case):
    mask = case.content_mask()
    H, W = case.pair.shape
    assert mask.shape == (H, W) and mask.dtype == bool
    # the pan moves the content 8 px to the right over the exposure: the 8 left columns show
    # reflected content at its start, every other column the real image throughout
    start_dx = case.pose_at(case.t_start_us)[0]
    cut = int(np.ceil(start_dx - 1e-9))
    assert 7 <= cut <= 8
    assert not mask[:, :cut].any() and mask[:, cut:].all()
