import pytest
import torch

from evstereo.errors import ConfigError, ShapeError
from evstereo.losses import SSIM, gaussian_window, gradient_magnitude, image_gradients, ssim


def test_image_gradients_hand_values():
    img = torch.tensor([[[[0.0, 1.0, 3.0], [2.0, 2.0, 2.0]]]])
    gx, gy = image_gradients(img)
    assert gx.shape == gy.shape == img.shape
    assert gx[0, 0].tolist() == [[1.0, 2.0, 0.0], [0.0, 0.0, 0.0]]
    assert gy[0, 0].tolist() == [[2.0, 1.0, -1.0], [0.0, 0.0, 0.0]]


def test_gradient_magnitude_is_zero_on_flat_images_with_a_finite_derivative():
    img = torch.full((1, 2, 4, 5), 0.3, dtype=torch.float64, requires_grad=True)
    mag = gradient_magnitude(img)
    assert torch.equal(mag, torch.zeros_like(mag))
    mag.sum().backward()
    assert torch.isfinite(img.grad).all()
    ramp = torch.tensor([[[[0.0, 3.0], [4.0, 8.0]]]])
    assert gradient_magnitude(ramp)[0, 0, 0, 0].item() == pytest.approx(5.0)


def test_gaussian_window_is_normalised_and_symmetric():
    g = gaussian_window(11, 1.5, dtype=torch.float64)
    assert g.shape == (11,)
    assert g.sum().item() == pytest.approx(1.0)
    torch.testing.assert_close(g, g.flip(0))
    assert g.argmax().item() == 5
    assert g[5] / g[6] == pytest.approx(torch.exp(torch.tensor(1 / (2 * 1.5**2))).item())


def test_ssim_of_identical_images_is_one():
    x = torch.rand(2, 3, 12, 14, generator=torch.Generator().manual_seed(0))
    out = ssim(x, x)
    assert out.shape == x.shape
    torch.testing.assert_close(out, torch.ones_like(out), atol=1e-5, rtol=0)


def test_ssim_of_constant_images_has_the_closed_form():
    a, b, c1 = 0.2, 0.6, 0.01**2
    x, y = torch.full((1, 1, 9, 9), a), torch.full((1, 1, 9, 9), b)
    expected = (2 * a * b + c1) / (a * a + b * b + c1)
    torch.testing.assert_close(ssim(x, y), torch.full_like(x, expected), atol=1e-5, rtol=0)


def test_zero_padding_only_changes_the_border():
    x, y = torch.full((1, 1, 16, 16), 0.2), torch.full((1, 1, 16, 16), 0.6)
    zero, rep = ssim(x, y, padding="zeros"), ssim(x, y)
    torch.testing.assert_close(zero[..., 5:-5, 5:-5], rep[..., 5:-5, 5:-5], atol=1e-5, rtol=0)
    assert (zero[..., 0, 0] - rep[..., 0, 0]).abs().item() > 1e-3


def test_ssim_matches_a_direct_windowed_computation_at_the_centre():
    gen = torch.Generator().manual_seed(3)
    x = torch.rand(1, 1, 11, 11, generator=gen, dtype=torch.float64)
    y = 0.5 * x + 0.3 * torch.rand(1, 1, 11, 11, generator=gen, dtype=torch.float64)
    g = gaussian_window(11, 1.5, dtype=torch.float64)
    w = torch.outer(g, g)
    mx, my = (w * x[0, 0]).sum(), (w * y[0, 0]).sum()
    vx = (w * x[0, 0] ** 2).sum() - mx**2
    vy = (w * y[0, 0] ** 2).sum() - my**2
    cxy = (w * x[0, 0] * y[0, 0]).sum() - mx * my
    c1, c2 = 0.01**2, 0.03**2
    expected = ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx**2 + my**2 + c1) * (vx + vy + c2))
    assert ssim(x, y)[0, 0, 5, 5].item() == pytest.approx(expected.item(), rel=1e-10)


def test_ssim_is_symmetric_and_bounded():
    gen = torch.Generator().manual_seed(1)
    x, y = torch.rand(1, 2, 10, 10, generator=gen), torch.rand(1, 2, 10, 10, generator=gen)
    torch.testing.assert_close(ssim(x, y), ssim(y, x))
    out = ssim(x, y)
    assert (out <= 1 + 1e-6).all() and (out >= -1 - 1e-6).all()
    assert out.mean() < 0.9


def test_ssim_gradcheck():
    gen = torch.Generator().manual_seed(2)
    x = torch.rand(1, 1, 6, 6, generator=gen, dtype=torch.float64, requires_grad=True)
    y = torch.rand(1, 1, 6, 6, generator=gen, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda a, b: ssim(a, b, window=5, sigma=1.0), (x, y))


def test_module_equals_function():
    gen = torch.Generator().manual_seed(4)
    x, y = torch.rand(1, 1, 8, 8, generator=gen), torch.rand(1, 1, 8, 8, generator=gen)
    torch.testing.assert_close(SSIM(window=7, sigma=2.0)(x, y), ssim(x, y, window=7, sigma=2.0))


def test_errors_name_what_was_expected():
    with pytest.raises(ShapeError, match=r"one shape, got \(1, 1, 4, 4\) and \(1, 1, 4, 5\)"):
        ssim(torch.rand(1, 1, 4, 4), torch.rand(1, 1, 4, 5))
    with pytest.raises(ShapeError, match=r"x must be \(N, C, H, W\), got shape \(4, 4\)"):
        ssim(torch.rand(4, 4), torch.rand(4, 4))
    with pytest.raises(ConfigError, match="odd positive size, got 4"):
        ssim(torch.rand(1, 1, 8, 8), torch.rand(1, 1, 8, 8), window=4)
    with pytest.raises(ConfigError, match="unknown SSIM padding 'wrap'"):
        SSIM(padding="wrap")
    with pytest.raises(ShapeError, match="reflect padding needs H and W > 5"):
        ssim(torch.rand(1, 1, 4, 4), torch.rand(1, 1, 4, 4), padding="reflect")
    with pytest.raises(ShapeError, match="floating tensor"):
        image_gradients(torch.zeros(1, 1, 3, 3, dtype=torch.int64))
