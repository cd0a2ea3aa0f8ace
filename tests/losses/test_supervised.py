import math

import pytest
import torch

from evstereo.errors import ConfigError, ShapeError
from evstereo.losses import SupervisedLoss, supervised_loss, valid_disparity_mask


def test_hand_value_over_valid_pixels_only():
    gt = torch.tensor([[[[1.0, 2.0, float("nan"), 0.0]]]])
    pred = torch.tensor([[[[1.5, 5.0, 7.0, 7.0]]]])
    # errors 0.5 -> 0.125, 3 -> 2.5; the NaN and the 0 are ignored
    assert supervised_loss(pred, gt).item() == pytest.approx((0.125 + 2.5) / 2)
    assert supervised_loss(pred, gt, beta=0.25).item() == pytest.approx((0.375 + 2.875) / 2)
    assert supervised_loss(pred, gt, max_disp_px=1.5).item() == pytest.approx(0.125)


def test_nan_ground_truth_gives_no_nan_gradient():
    gt = torch.tensor([[[[float("nan"), 2.0]]]])
    pred = torch.tensor([[[[1.0, 1.0]]]], requires_grad=True)
    supervised_loss(pred, gt).backward()
    assert torch.isfinite(pred.grad).all() and pred.grad[0, 0, 0, 0] == 0


def test_coarse_predictions_are_upsampled_and_rescaled():
    gt = torch.full((1, 1, 4, 8), 4.0)
    half = torch.full((1, 1, 2, 4), 2.0)  # 2 px on the half grid = 4 px on the full one
    assert supervised_loss([half, gt.clone()], gt).item() == pytest.approx(0.0, abs=1e-6)
    wrong = torch.full((1, 1, 2, 4), 3.0)  # 6 px -> error 2 -> 1.5
    got = supervised_loss([wrong, gt.clone()], gt, weights=(0.5, 1.0))
    assert got.item() == pytest.approx(0.75)
    module = SupervisedLoss(weights=(0.5, 1.0))
    assert module([wrong, gt.clone()], gt) == got


def test_valid_mask_and_errors():
    gt = torch.tensor([[[[1.0, 0.0, math.inf, 3.0]]]])
    assert valid_disparity_mask(gt).tolist() == [[[[True, False, False, True]]]]
    assert valid_disparity_mask(gt, zero_is_invalid=False).tolist() == [
        [[[True, True, False, True]]]
    ]
    mask = torch.tensor([[[[False, True, True, True]]]])
    got = supervised_loss(torch.zeros(1, 1, 1, 4), gt, mask)  # 0 and 3 -> (0 + 2.5) / 2
    assert got.item() == pytest.approx(1.25)
    with pytest.raises(ConfigError, match="2 predictions but 1 weights"):
        supervised_loss([gt, gt], gt, weights=(1.0,))
    with pytest.raises(ShapeError, match="at least one prediction"):
        supervised_loss([], gt)
    with pytest.raises(ShapeError, match=r"gt must be \(N, 1, H, W\)"):
        supervised_loss(gt, gt[0, 0])
