"""SGBM anchor: known shifts, the horizontal fill, the 8-bit conversions, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, ShapeError
from evstereo.eval.metrics import stereo_metrics
from evstereo.eval.sgbm import (
    SgbmMatcher,
    fill_invalid_horizontal,
    signed_sum_uint8,
    to_gray_uint8,
)


def textured_pair(rng: np.random.Generator, shift: int, height: int = 48, width: int = 96):
    """A smooth random texture and the same texture shifted left by ``shift`` pixels
    (the right view of a fronto-parallel plane at disparity ``shift``)."""
    import cv2

    wide = rng.random((height, width + shift)).astype(np.float32)
    wide = cv2.GaussianBlur(wide, (0, 0), 1.0)
    wide = (wide - wide.min()) / (wide.max() - wide.min())
    left = wide[:, :width]
    right = wide[:, shift:]  # right(x_r) = left(x_r + d): x_r = x_l - d
    return left, right


@pytest.mark.parametrize("shift", [3, 7])
def test_constant_shift_is_recovered(rng, shift):
    left, right = textured_pair(rng, shift)
    pred = SgbmMatcher(max_disp_px=16).predict(left, right)
    gt = np.full(left.shape, float(shift), np.float32)
    m = stereo_metrics(pred, gt)
    assert m["epe"] < 1.0, m
    assert m["bad3"] < 0.05, m
    assert pred.shape == left.shape and pred.dtype == np.float32


def test_match_marks_invalid_as_nan_and_predict_fills(rng):
    left, right = textured_pair(rng, 5)
    right[:, 40:60] = 0.5  # a flat patch: no unique match there
    raw = SgbmMatcher(max_disp_px=16, fill=False).predict(left, right)
    assert np.isnan(raw).any()
    filled = SgbmMatcher(max_disp_px=16).predict(left, right)
    assert np.isfinite(filled).all()
    finite = np.isfinite(raw)
    np.testing.assert_array_equal(filled[finite], raw[finite])


def test_num_disparities_is_a_multiple_of_16():
    assert SgbmMatcher(max_disp_px=10).num_disparities == 16
    assert SgbmMatcher(max_disp_px=33).num_disparities == 48
    p = SgbmMatcher(max_disp_px=48).params()
    assert (p["numDisparities"], p["blockSize"], p["P1"], p["P2"]) == (48, 5, 200, 800)
    assert p["mode"] == "SGBM_3WAY"


def test_fill_takes_the_smaller_neighbour():
    d = np.array([[np.nan, 4.0, np.nan, 2.0, np.nan], [np.nan] * 5], np.float32)
    np.testing.assert_array_equal(
        fill_invalid_horizontal(d), [[4.0, 4.0, 2.0, 2.0, 2.0], [0.0] * 5]
    )


@settings(max_examples=40, deadline=None)
@given(st.lists(st.one_of(st.none(), st.floats(0, 50)), min_size=1, max_size=12))
def test_fill_keeps_valid_values_and_stays_within_their_range(row):
    d = np.array([[np.nan if v is None else v for v in row]], np.float32)
    out = fill_invalid_horizontal(d)
    valid = np.isfinite(d)
    assert np.isfinite(out).all()
    np.testing.assert_array_equal(out[valid], d[valid])
    if valid.any():
        assert out.min() >= d[valid].min() and out.max() <= d[valid].max()


def test_conversions():
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[..., 1] = 200
    assert to_gray_uint8(rgb).tolist() == [[117] * 3] * 2
    assert to_gray_uint8(np.ones((2, 2), np.float32)).tolist() == [[255, 255]] * 2
    voxel = np.zeros((3, 2, 2), np.float32)
    voxel[:, 0, 0], voxel[:, 1, 1] = 1.0, -1.0
    assert signed_sum_uint8(voxel).tolist() == [[255, 128], [128, 1]]


def test_errors():
    with pytest.raises(ShapeError, match="one size"):
        SgbmMatcher().match(np.zeros((8, 8)), np.zeros((8, 9)))
    with pytest.raises(ShapeError, match=r"\(H, W\)"):
        to_gray_uint8(np.zeros((2, 2, 4)))
    with pytest.raises(ConfigError, match="block_size"):
        SgbmMatcher(block_size=4)
    with pytest.raises(ConfigError, match="max_disp_px"):
        SgbmMatcher(max_disp_px=0)
