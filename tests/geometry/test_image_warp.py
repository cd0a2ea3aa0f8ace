import torch

from evstereo.geometry import left_right_consistency, warp_left_to_right, warp_right_to_left


def test_zero_disparity_is_identity():
    image = torch.rand(2, 3, 7, 9)
    zero = torch.zeros(2, 1, 7, 9)
    for warp in (warp_right_to_left, warp_left_to_right):
        out, valid = warp(image, zero)
        torch.testing.assert_close(out, image)
        assert valid.all()


def test_integer_shift_matches_the_sign_convention():
    right = torch.rand(1, 1, 4, 10)
    left_from_right, valid = warp_right_to_left(right, torch.full((1, 1, 4, 10), 2.0))
    torch.testing.assert_close(left_from_right[..., 2:], right[..., :-2])
    assert not valid[..., :2].any() and valid[..., 2:].all()
    right_from_left, _ = warp_left_to_right(right, torch.full((1, 1, 4, 10), 3.0))
    torch.testing.assert_close(right_from_left[..., :-3], right[..., 3:])


def test_left_right_check_flags_inconsistent_pixels():
    d_left = torch.full((1, 1, 3, 12), 2.0)
    d_right = torch.full((1, 1, 3, 12), 2.0)
    d_right[..., 5] = 9.0  # seen from left columns 7
    mask = left_right_consistency(d_left, d_right, threshold_px=1.0)
    assert not mask[..., :2].any()
    assert not mask[..., 7].any()
    assert mask[..., 8:].all()


def test_warp_is_differentiable():
    image = torch.rand(1, 1, 5, 6, dtype=torch.float64)
    disparity = torch.full((1, 1, 5, 6), 1.3, dtype=torch.float64, requires_grad=True)
    out, _ = warp_right_to_left(image, disparity)
    out.sum().backward()
    assert disparity.grad is not None and torch.isfinite(disparity.grad).all()
