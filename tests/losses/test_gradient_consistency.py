import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from evstereo.errors import ConfigError, ShapeError
from evstereo.losses import (
    GradientConsistencyLoss,
    gradient_consistency,
    gradient_consistency_multiscale,
    occlusion_mask,
)

H, W, TRUE_D = 32, 48, 3


@pytest.fixture
def shifted_pair(rng):
    """A smooth random texture and its copy seen by a camera TRUE_D px to the right."""
    texture = gaussian_filter(rng.random((H, W + 8)), 1.0)
    texture = (texture - texture.min()) / (texture.max() - texture.min())
    t = torch.tensor(texture, dtype=torch.float32)[None, None]
    return t[..., :W], t[..., TRUE_D : TRUE_D + W]  # left(x) = right(x - TRUE_D)


def constant(d: float) -> torch.Tensor:
    return torch.full((1, 1, H, W), float(d))


@pytest.mark.parametrize("form", ["magnitude", "direction"])
@pytest.mark.parametrize("scales", [(1,), (1, 2, 4)])
def test_scan_over_constant_disparities_has_its_minimum_at_the_truth(shifted_pair, form, scales):
    left, right = shifted_pair
    values = [
        gradient_consistency_multiscale(
            left, right, constant(d), constant(d), scales=scales, gradient_form=form
        ).item()
        for d in range(9)
    ]
    assert int(np.argmin(values)) == TRUE_D
    assert all(0.0 <= v <= 1.0 for v in values)
    others = [v for d, v in enumerate(values) if d != TRUE_D]
    assert min(others) > values[TRUE_D] + 0.05


def test_single_scale_is_near_zero_at_the_truth(shifted_pair):
    left, right = shifted_pair
    assert gradient_consistency(left, right, constant(TRUE_D), constant(TRUE_D)).item() < 0.02
    assert gradient_consistency(left, right, constant(TRUE_D + 2), constant(TRUE_D + 2)) > 0.2


def test_identical_views_at_zero_disparity_give_zero():
    img = torch.rand(2, 1, 16, 16, generator=torch.Generator().manual_seed(0))
    zero = torch.zeros(2, 1, 16, 16)
    assert gradient_consistency(img, img, zero, zero).item() == pytest.approx(0.0, abs=1e-5)
    assert gradient_consistency(img, img, zero).item() == pytest.approx(0.0, abs=1e-5)


def test_rho_compensates_a_weaker_event_gradient(shifted_pair):
    left, right = shifted_pair
    weak = 0.5 * right
    d = constant(TRUE_D)
    matched = gradient_consistency(left, weak, d, d, rho=2.0)
    unmatched = gradient_consistency(left, weak, d, d, rho=1.0)
    same = gradient_consistency(left, right, d, d)
    assert matched.item() == pytest.approx(same.item(), abs=1e-5)
    assert unmatched > matched


def test_multiscale_with_one_scale_equals_the_single_scale_term(shifted_pair):
    left, right = shifted_pair
    d_left, d_right = constant(2.5), constant(2.0)
    d_right[..., 10:14] = 9.0  # a disagreeing band, so the occlusion mask matters
    single = gradient_consistency(left, right, d_left, d_right)
    multi = gradient_consistency_multiscale(left, right, d_left, d_right, scales=(1,))
    torch.testing.assert_close(multi, single)
    unmasked = gradient_consistency(left, right, d_left, d_right, use_occlusion_mask=False)
    assert unmasked.item() != pytest.approx(single.item(), abs=1e-6)
    masks = occlusion_mask(d_left, d_right, 2.0)
    given = gradient_consistency(left, right, d_left, d_right, masks=masks)
    torch.testing.assert_close(given, single)


def test_rgb_left_against_a_one_channel_right(shifted_pair):
    left, right = shifted_pair
    rgb = left.expand(1, 3, H, W)
    values = [gradient_consistency(rgb, right, constant(d), constant(d)).item() for d in range(6)]
    assert int(np.argmin(values)) == TRUE_D


def test_gradient_reaches_the_disparity(shifted_pair):
    left, right = shifted_pair
    d_left = (constant(TRUE_D) + 0.4).requires_grad_()
    d_right = (constant(TRUE_D) + 0.4).requires_grad_()
    loss = gradient_consistency_multiscale(left, right, d_left, d_right)
    loss.backward()
    assert torch.isfinite(d_left.grad).all() and d_left.grad.abs().sum() > 0
    assert d_left.grad.sum() > 0  # too large: the loss pushes the disparity down


def test_module_equals_function(shifted_pair):
    left, right = shifted_pair
    d = constant(2.0)
    module = GradientConsistencyLoss(rho=1.5, scales=(1, 2), gradient_form="direction")
    expected = gradient_consistency_multiscale(
        left, right, d, d, rho=1.5, scales=(1, 2), gradient_form="direction"
    )
    torch.testing.assert_close(module(left, right, d, d), expected)


def test_errors():
    img, d = torch.rand(1, 1, 8, 8), torch.zeros(1, 1, 8, 8)
    with pytest.raises(ShapeError, match=r"disparity_left must be \(N, 1, H, W\), got shape"):
        gradient_consistency(img, img, torch.zeros(1, 2, 8, 8))
    with pytest.raises(ShapeError, match=r"left \(1, 1, 8, 8\) and right \(1, 1, 8, 9\)"):
        gradient_consistency(img, torch.rand(1, 1, 8, 9), d)
    with pytest.raises(ConfigError, match="unknown gradient_form 'sobel'"):
        gradient_consistency(img, img, d, gradient_form="sobel")
    with pytest.raises(ConfigError, match="unknown gradient_form"):
        GradientConsistencyLoss(gradient_form="sobel")
    with pytest.raises(ShapeError, match="without disparity_right"):
        gradient_consistency(img, img, d, masks=(d.bool(), d.bool()))
    with pytest.raises(ConfigError, match="scales must be positive integers"):
        gradient_consistency_multiscale(img, img, d, d, scales=(1, 0))
    with pytest.raises(ConfigError, match="scale_weights must be 2"):
        gradient_consistency_multiscale(img, img, d, d, scales=(1, 2), scale_weights=(1.0,))
    with pytest.raises(ShapeError, match="scale 16 is too large"):
        gradient_consistency_multiscale(img, img, d, d, scales=(16,))


def test_gradcheck_with_respect_to_the_disparities():
    gen = torch.Generator().manual_seed(5)
    left = torch.rand(1, 1, 6, 8, generator=gen, dtype=torch.float64)
    right = torch.rand(1, 1, 6, 8, generator=gen, dtype=torch.float64)
    d_left = (
        1.3 + 0.4 * torch.rand(1, 1, 6, 8, generator=gen, dtype=torch.float64)
    ).requires_grad_()
    d_right = (
        1.3 + 0.4 * torch.rand(1, 1, 6, 8, generator=gen, dtype=torch.float64)
    ).requires_grad_()

    def loss(a, b):
        return gradient_consistency(
            left, right, a, b, window=3, sigma=1.0, use_occlusion_mask=False
        )

    assert torch.autograd.gradcheck(loss, (d_left, d_right))
