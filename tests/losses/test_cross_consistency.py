import pytest
import torch

from evstereo.errors import ShapeError
from evstereo.losses import CrossConsistencyLoss, cross_consistency, make_cross_pairs

H, W = 4, 10


def full(v: float) -> torch.Tensor:
    return torch.full((1, 1, H, W), float(v))


def test_mirrored_pair_of_a_shifted_texture_is_the_mirror_swapped_pair():
    gen = torch.Generator().manual_seed(0)
    texture = torch.rand(1, 1, H, W + 2, generator=gen)
    left, right = texture[..., :W], texture[..., 2 : 2 + W]  # true disparity 2
    pairs = make_cross_pairs(left, right, full(2), full(2))
    assert pairs.mirrored
    # intensity seen from the right view is the right image (where valid), then mirrored
    keep_r = pairs.mask_right[0, 0]
    torch.testing.assert_close(pairs.left_input.flip(-1)[0, 0][keep_r], right[0, 0][keep_r])
    keep_l = pairs.mask_left[0, 0]
    torch.testing.assert_close(pairs.right_input.flip(-1)[0, 0][keep_l], left[0, 0][keep_l])
    assert pairs.mask_left[0, 0, 0].tolist() == [False, False] + [True] * (W - 2)
    assert pairs.mask_right[0, 0, 0].tolist() == [True] * (W - 2) + [False, False]


def test_unmirrored_pair_keeps_the_views_in_place():
    img_l, img_r = torch.rand(1, 3, H, W), torch.rand(1, 1, H, W)
    pairs = make_cross_pairs(img_l, img_r, full(0), full(0), mirror=False)
    torch.testing.assert_close(pairs.left_input, img_r)  # event modality first
    torch.testing.assert_close(pairs.right_input, img_l)
    assert pairs.mask_left.all() and pairs.mask_right.all()


def test_pairs_do_not_carry_the_disparity_gradient():
    d = full(1).requires_grad_()
    img = torch.rand(1, 1, H, W)
    pairs = make_cross_pairs(img, img, d, d)
    assert not pairs.left_input.requires_grad and not pairs.right_input.requires_grad


def test_zero_when_the_swapped_pair_gives_back_the_originals():
    gen = torch.Generator().manual_seed(1)
    d_left = 5 * torch.rand(2, 1, H, W, generator=gen)
    d_right = 5 * torch.rand(2, 1, H, W, generator=gen)
    # mirrored: the first output lives on the mirrored right grid, the second on the left one
    assert cross_consistency(d_left, d_right, d_right.flip(-1), d_left.flip(-1)).item() == 0.0
    assert cross_consistency(d_left, d_right, d_left, d_right, mirrored=False).item() == 0.0


def test_hand_values_and_masks():
    # mirrored: D~^r = flip(first) = 4 -> |3 - 4| = 1;  D~^l = flip(second) = 2 -> 0
    assert cross_consistency(full(2), full(3), full(4), full(2)).item() == pytest.approx(0.5)
    # not mirrored: D~^l = 4 -> 2;  D~^r = 2 -> 1
    got = cross_consistency(full(2), full(3), full(4), full(2), mirrored=False)
    assert got.item() == pytest.approx(1.5)
    second = full(2)
    second[..., 0] = 12.0  # flips to the last left column
    mask_left = torch.ones(1, 1, H, W, dtype=torch.bool)
    mask_left[..., -1] = False
    got = cross_consistency(full(2), full(3), full(3), second, mask_left=mask_left)
    assert got.item() == 0.0


def test_gradients_and_detach_original():
    d_left, d_right = full(2).requires_grad_(), full(3).requires_grad_()
    first, second = full(4).requires_grad_(), full(1).requires_grad_()
    cross_consistency(d_left, d_right, first, second, detach_original=True).backward()
    assert d_left.grad is None and d_right.grad is None
    assert first.grad.abs().sum() > 0 and second.grad.abs().sum() > 0
    cross_consistency(d_left, d_right, first, second).backward()
    assert d_left.grad.abs().sum() > 0


def test_module_equals_function():
    img = torch.rand(1, 1, H, W)
    d_left, d_right = full(1), full(1.5)
    pairs = make_cross_pairs(img, img, d_left, d_right)
    first, second = full(2), full(1)
    expected = cross_consistency(
        d_left, d_right, first, second, mask_left=pairs.mask_left, mask_right=pairs.mask_right
    )
    torch.testing.assert_close(
        CrossConsistencyLoss()(d_left, d_right, first, second, pairs), expected
    )


def test_errors():
    with pytest.raises(ShapeError, match="cross_disparity_first"):
        cross_consistency(full(1), full(1), torch.zeros(1, 1, H, W + 1), full(1))
    with pytest.raises(ShapeError, match=r"mask_left must be a \(N, 1, H, W\) tensor"):
        cross_consistency(full(1), full(1), full(1), full(1), mask_left=torch.ones(H, W))
    with pytest.raises(ShapeError, match=r"disparity_right must be \(N, 1, H, W\)"):
        make_cross_pairs(torch.rand(1, 1, H, W), torch.rand(1, 1, H, W), full(1), torch.rand(H, W))
