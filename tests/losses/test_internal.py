import pytest
import torch

from evstereo.errors import ShapeError
from evstereo.losses import InternalLoss, internal_loss, make_internal_pairs


def test_internal_loss_is_the_mean_absolute_disparity():
    d = torch.tensor([[[[1.0, -2.0], [3.0, 0.0]]]])
    assert internal_loss([d]).item() == pytest.approx(1.5)
    # terms are averaged: (1.5 + 4) / 2
    assert internal_loss([d, torch.full((1, 1, 2, 2), 4.0)]).item() == pytest.approx(2.75)
    mask = torch.tensor([[[[True, False], [False, False]]]])
    assert internal_loss([d], [mask]).item() == pytest.approx(1.0)
    assert internal_loss([d], [torch.zeros_like(mask)]).item() == 0.0


def test_pairs_share_one_view_and_carry_masks():
    gen = torch.Generator().manual_seed(0)
    texture = torch.rand(1, 1, 3, 10, generator=gen)
    left, right = texture[..., :8], texture[..., 2:10]  # true disparity 2
    d = torch.full((1, 1, 3, 8), 2.0)
    pairs = make_internal_pairs(left, right, d, d)
    keep = pairs.mask_left[0, 0]
    torch.testing.assert_close(pairs.left_other[0, 0][keep], left[0, 0][keep])
    keep = pairs.mask_right[0, 0]
    torch.testing.assert_close(pairs.right_intensity[0, 0][keep], right[0, 0][keep])
    assert pairs.left_intensity is left and pairs.right_other is right
    assert pairs.mask_left[0, 0, 0].tolist() == [False, False] + [True] * 6


def test_gradient_and_module():
    gen = torch.Generator().manual_seed(1)
    d = torch.randn(1, 1, 4, 6, generator=gen, dtype=torch.float64, requires_grad=True)
    internal_loss([d]).backward()
    torch.testing.assert_close(d.grad, torch.sign(d.detach()) / d.numel())
    img = torch.rand(1, 1, 4, 6)
    pairs = make_internal_pairs(img, img, torch.ones(1, 1, 4, 6), torch.ones(1, 1, 4, 6))
    a, b = torch.full((1, 1, 4, 6), 2.0), torch.full((1, 1, 4, 6), -1.0)
    expected = internal_loss([a, b], [pairs.mask_left, pairs.mask_right])
    assert InternalLoss()([a], [b], pairs) == expected
    assert InternalLoss()([a], [b]).item() == pytest.approx(1.5)


def test_errors():
    d = torch.zeros(1, 1, 2, 2)
    with pytest.raises(ShapeError, match="at least one disparity"):
        internal_loss([])
    with pytest.raises(ShapeError, match="got 2 disparities but 1 masks"):
        internal_loss([d, d], [None])
    with pytest.raises(ShapeError, match=r"disparities\[0\] must be \(N, 1, H, W\)"):
        internal_loss([torch.zeros(1, 3, 2, 2)])
