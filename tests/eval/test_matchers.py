"""Matchers: SGBM with its right input on the RightInput front end, build_matcher, and the
evaluation loop's per-frame predictions."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from evstereo.errors import ConfigError
from evstereo.eval import (
    SgbmMatcher,
    SgbmStereo,
    build_matcher,
    evaluate_stereo,
    known_matchers,
    predict_frames,
    score_frames,
)
from evstereo.eval.sgbm import signed_sum_uint8, to_gray_uint8
from evstereo.inputs import event_windows
from evstereo.testing import random_events
from tests.eval.test_stereo_eval import root  # noqa: F401  (the tiny data set fixture)

H, W = 24, 40


@pytest.fixture
def pair():
    rng = np.random.default_rng(0)
    left = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    return left, random_events(rng, 3000, H, W, span_us=60_000)


def test_sgbm_fill_fills_its_invalid_pixels_along_the_row(pair):
    from evstereo.eval.sgbm import fill_invalid_horizontal

    left, events = pair
    raw = SgbmStereo("voxel").disparity(left, events)
    filled = SgbmStereo("voxel", fill=True).disparity(left, events)
    assert np.isnan(raw).any() and np.isfinite(filled).all()
    np.testing.assert_array_equal(filled, fill_invalid_horizontal(raw))


def test_sgbm_on_events_matches_the_signed_voxel_sum(pair):
    left, events = pair
    matcher = SgbmStereo("voxel")
    got = matcher.disparity(left, events)
    windows, _ = event_windows(events, num_bins=5, window_ms=50.0)
    expected = SgbmMatcher(equalize=False).match(
        to_gray_uint8(left), signed_sum_uint8(windows[-1].numpy())
    )
    np.testing.assert_array_equal(got, expected)
    d_left, d_right = matcher.predict(left, events)
    np.testing.assert_array_equal(d_left, expected)
    assert d_right.shape == (H, W) and d_right.dtype == np.float32
    assert matcher.describe() == "sgbm (voxel)" and matcher.max_disp_px == 48.0


def test_sgbm_gray_takes_the_right_image(pair):
    left, events = pair
    matcher = SgbmStereo("gray", max_disp_px=16)
    right = np.roll(left[..., 0], -3, axis=1)
    assert matcher.disparity(left, right).shape == (H, W)
    with pytest.raises(ConfigError, match="right image, not events"):
        matcher.disparity(left, events)


def test_build_matcher_names(tmp_path):
    assert known_matchers() == ["edge-sgbm", "sgbm"]
    assert isinstance(build_matcher("sgbm", right="voxel"), SgbmStereo)
    edge = build_matcher("edge-sgbm", max_disp_px=32)
    assert edge.name == "edge-sgbm" and edge.max_disp_px == 32
    with pytest.raises(ConfigError, match="apply to sgbm only: edge-sgbm"):
        build_matcher("edge-sgbm", right="voxel")
    sgbm = SgbmStereo("voxel")
    assert build_matcher(sgbm) is sgbm
    with pytest.raises(ConfigError, match="apply to sgbm only; a model"):
        build_matcher(str(tmp_path), right="gray")
    with pytest.raises(ConfigError, match="takes its right input as built"):
        build_matcher(sgbm, right="gray")


def test_evaluate_keeps_each_frame_and_the_loop_gives_the_same_figures(root):  # noqa: F811
    frames = []
    result = evaluate_stereo("sgbm", root, right="gray", limit=2, on_frame=frames.append)
    assert len(frames) == result["n_frames"] == 2
    assert all(f.disparity.shape == f.ground_truth.shape for f in frames)
    assert all(np.isfinite(f.disparity).all() for f in frames)
    again = score_frames(frames)
    assert again["overall"]["epe"] == pytest.approx(result["epe"])
    assert again["invalid_fraction"] == pytest.approx(result["sgbm"]["invalid_fraction"])


def test_predict_frames_counts_what_a_matcher_leaves_invalid():
    class HalfInvalid:
        name, max_disp_px = "half", 8.0

        def disparity_batch(self, batch):
            d = torch.full((1, 1, 2, 4), 2.0)
            d[..., :2] = float("nan")
            return d

    batch = {
        "disparity_left": torch.full((1, 1, 2, 4), 2.0),
        "sequence": ["s"],
        "frame_index": torch.tensor([3]),
    }
    (frame,) = predict_frames(HalfInvalid(), [batch])
    assert (frame.n_invalid, frame.n_counted, frame.frame_index) == (4, 8, 3)
    np.testing.assert_array_equal(frame.disparity, np.full((2, 4), 2.0, np.float32))


@pytest.mark.parametrize("model", ["sgbm", "edge-sgbm"])
def test_predict_and_align_commands_take_classical_matchers(pair, tmp_path, model):
    from evstereo.cli import main
    from evstereo.events import write
    from evstereo.viz import save_png

    left, events = pair
    left_path = save_png(tmp_path / "left.png", left)
    events_path = tmp_path / "events.npz"
    write(events, events_path)
    out = tmp_path / "d.npy"
    argv = ["predict", "--left", str(left_path), "--events", str(events_path), "--model", model]
    assert main([*argv, "--out", str(out)]) == 0
    disparity = np.load(out)
    assert disparity.shape == (H, W) and disparity.dtype == np.float32
    finite = disparity[np.isfinite(disparity)]
    assert finite.size == 0 or (finite.min() >= 0 and finite.max() <= 48)
    aligned = tmp_path / "aligned.h5"
    argv = ["align", "--events", str(events_path), "--model", model, "--left", str(left_path)]
    assert main([*argv, "--out", str(aligned)]) == 0
    assert aligned.is_file()
