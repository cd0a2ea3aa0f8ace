"""Tests of the reconstruction losses."""

from __future__ import annotations

import pytest
import torch

from evstereo.errors import ShapeError
from evstereo.recon.losses import (
    l1_loss,
    reconstruction_loss,
    ssim_loss,
    temporal_consistency_loss,
)


def test_l1_known_values_and_mask() -> None:
    pred = torch.tensor([[[[0.0, 1.0], [0.5, 0.5]]]])
    target = torch.zeros(1, 1, 2, 2)
    assert l1_loss(pred, target).item() == pytest.approx(0.5)
    mask = torch.tensor([[[[True, False], [True, True]]]])
    assert l1_loss(pred, target, mask).item() == pytest.approx(1.0 / 3.0)
    assert l1_loss(pred, target, torch.zeros_like(mask)).item() == 0.0


def test_ssim_loss_bounds() -> None:
    torch.manual_seed(0)
    x = torch.rand(2, 1, 16, 16)
    assert ssim_loss(x, x).item() == pytest.approx(0.0, abs=1e-6)
    far = ssim_loss(x, 1 - x).item()
    near = ssim_loss(x, (x + 0.05).clamp(0, 1)).item()
    assert 0 < near < far <= 1


def test_temporal_term_is_zero_for_constant_offset_and_penalises_flicker() -> None:
    torch.manual_seed(0)
    g = torch.rand(1, 4, 1, 5, 5)
    assert temporal_consistency_loss(g + 0.2, g).item() == pytest.approx(0.0, abs=1e-7)
    flicker = g.clone()
    flicker[:, 1::2] += 0.1  # alternate frames brighter
    assert temporal_consistency_loss(flicker, g).item() == pytest.approx(0.1, rel=1e-5)
    with pytest.raises(ShapeError, match="T >= 2"):
        temporal_consistency_loss(g[:, :1], g[:, :1])


def test_losses_gradcheck_float64() -> None:
    torch.manual_seed(0)
    pred = torch.rand(1, 2, 1, 6, 6, dtype=torch.float64, requires_grad=True)
    target = torch.rand(1, 2, 1, 6, 6, dtype=torch.float64)
    assert torch.autograd.gradcheck(
        lambda p: reconstruction_loss(p, target)["total"], (pred,), eps=1e-6, atol=1e-5
    )


def test_reconstruction_loss_terms_and_shapes() -> None:
    torch.manual_seed(0)
    pred, target = torch.rand(2, 3, 1, 12, 12), torch.rand(2, 3, 1, 12, 12)
    terms = reconstruction_loss(pred, target, l1_weight=1.0, ssim_weight=0.5, temporal_weight=2.0)
    assert set(terms) == {"total", "l1", "ssim", "temporal"}
    expected = terms["l1"] + 0.5 * terms["ssim"] + 2.0 * terms["temporal"]
    assert terms["total"].item() == pytest.approx(expected.item())
    single = reconstruction_loss(pred[:, :1], target[:, :1])
    assert single["temporal"].item() == 0.0
    with pytest.raises(ShapeError, match="5-D"):
        reconstruction_loss(pred[:, 0], target[:, 0])
    with pytest.raises(ShapeError, match="one shape"):
        l1_loss(pred[:, 0], target[:, 0, :, :6])
