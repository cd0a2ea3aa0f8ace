import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from evstereo.errors import ShapeError
from evstereo.eval import MetricsAccumulator, accumulate, stereo_metrics


def test_hand_case_with_nan_and_zero_ground_truth():
    gt = np.array([[1.0, 2.0, 10.0, 100.0], [np.nan, 0.0, 4.0, 3.0]])
    pred = np.array([[1.5, 4.0, 14.0, 104.5], [0.0, 9.0, 4.0, 2.0]])
    m = stereo_metrics(pred, gt)
    # valid: 1, 2, 10, 100, 4, 3 -> errors 0.5, 2, 4, 4.5, 0, 1
    assert m["n_valid"] == 6 and m["n_nonfinite"] == 0
    assert m["epe"] == pytest.approx(12.0 / 6)
    assert m["bad1"] == pytest.approx(3 / 6)  # 1.0 exactly is not > 1
    assert m["bad3"] == pytest.approx(2 / 6)
    assert m["bad5"] == 0.0
    # D1: > 3 px and > 5 %: 4 at gt 10 yes, 4.5 at gt 100 no
    assert m["d1"] == pytest.approx(1 / 6)


def test_mean_is_over_valid_pixels_not_all_pixels():
    gt = np.array([2.0, np.nan, np.nan, np.nan])
    m = stereo_metrics(np.array([4.0, 0.0, 0.0, 0.0]), gt)
    assert m["epe"] == 2.0 and m["n_valid"] == 1


def test_valid_mask_replaces_the_zero_rule_but_not_finiteness():
    gt = np.array([0.0, 1.0, np.nan])
    pred = np.array([2.0, 1.0, 1.0])
    m = stereo_metrics(pred, gt, valid=np.array([True, True, True]))
    assert m["n_valid"] == 2 and m["epe"] == pytest.approx(1.0)
    assert stereo_metrics(pred, gt, zero_is_invalid=False)["n_valid"] == 2
    assert stereo_metrics(pred, gt, max_disp_px=1.0)["n_valid"] == 0


def test_torch_and_numpy_agree():
    gen = torch.Generator().manual_seed(0)
    gt = 10 * torch.rand(2, 1, 5, 6, generator=gen)
    pred = gt + 4 * torch.randn(2, 1, 5, 6, generator=gen)
    a = stereo_metrics(pred, gt)
    b = stereo_metrics(pred.numpy(), gt.numpy())
    assert a == pytest.approx(b)


def test_nonfinite_predictions_count_as_bad_and_empty_sets_are_nan():
    m = stereo_metrics(np.array([np.nan, 1.0]), np.array([1.0, 1.0]))
    assert math.isnan(m["epe"]) and m["bad1"] == 0.5 and m["bad5"] == 0.5
    assert m["n_nonfinite"] == 1
    empty = stereo_metrics(np.ones(3), np.zeros(3))
    assert empty["n_valid"] == 0 and all(math.isnan(empty[k]) for k in ("epe", "bad1", "d1"))


def test_accumulator_pixel_weighted_sequence_and_frame_means():
    acc = MetricsAccumulator()
    frame = acc.update(np.array([3.0, 3.0, 3.0]), np.ones(3), sequence="a")  # err 2 x 3
    assert frame["epe"] == 2.0
    acc.update(np.array([1.0]), np.ones(1), sequence="a")  # err 0
    acc.update(np.array([5.0, np.nan]), np.array([1.0, np.nan]), sequence="b")  # err 4
    r = acc.result()
    assert r["n_frames"] == 3
    assert r["overall"]["epe"] == pytest.approx(10.0 / 5) and r["overall"]["n_valid"] == 5
    assert r["per_sequence"]["a"]["epe"] == pytest.approx(6.0 / 4)
    assert r["per_sequence"]["b"]["bad3"] == 1.0
    assert r["sequence_mean"]["epe"] == pytest.approx((1.5 + 4.0) / 2)
    assert r["frame_mean"]["epe"] == pytest.approx((2.0 + 0.0 + 4.0) / 3)
    assert r["overall"]["bad1"] == pytest.approx(4 / 5)


def test_accumulate_takes_tuples():
    r = accumulate([(np.ones(2), np.full(2, 2.0)), (np.ones(2), np.ones(2), None, "x")])
    assert set(r["per_sequence"]) == {"all", "x"}
    assert r["overall"]["epe"] == pytest.approx(0.5)
    with pytest.raises(ShapeError, match="sample 0 must be"):
        accumulate([(np.ones(2),)])


def test_errors_name_the_shapes():
    with pytest.raises(ShapeError, match=r"one shape, got \(2, 3\) and \(3, 2\)"):
        stereo_metrics(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ShapeError, match=r"valid must have gt's shape \(2,\), got \(3,\)"):
        stereo_metrics(np.zeros(2), np.ones(2), valid=np.ones(3, dtype=bool))
    with pytest.raises(ShapeError, match="numeric"):
        stereo_metrics(np.array(["a"]), np.array(["b"]))


finite = st.floats(0.0, 100.0, allow_nan=False, width=32)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float32, 12, elements=finite), arrays(np.float32, 12, elements=finite))
def test_rates_are_ordered_and_invariant_to_layout(pred, gt):
    m = stereo_metrics(pred, gt)
    if m["n_valid"] == 0:
        return
    assert 0 <= m["bad5"] <= m["bad3"] <= m["bad1"] <= 1
    assert m["d1"] <= m["bad3"] and m["epe"] >= 0
    assert stereo_metrics(pred.reshape(3, 4), gt.reshape(3, 4)) == pytest.approx(m)
    order = np.arange(12)[::-1]
    assert stereo_metrics(pred[order], gt[order]) == pytest.approx(m)
