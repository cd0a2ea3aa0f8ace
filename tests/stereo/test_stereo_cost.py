"""Correlation volumes, row sampling, soft-argmin, PatchMatch helpers."""

from __future__ import annotations

import pytest
import torch

from evstereo.errors import ShapeError
from evstereo.stereo.cost import (
    Correlation,
    correlate_at_disparities,
    correlation_volume,
    sample_along_rows,
    soft_argmin,
    upsample_disparity,
)
from evstereo.stereo.patchmatch import initial_samples, propagate


def test_correlation_volume_peaks_at_true_shift() -> None:
    g = torch.Generator().manual_seed(0)
    right = torch.nn.functional.normalize(torch.randn(1, 6, 5, 40, generator=g), dim=1)
    left = torch.roll(right, shifts=3, dims=-1)  # left(x) = right(x - 3)
    volume = correlation_volume(left, right, 8)
    assert volume.shape == (1, 8, 5, 40)
    assert (volume[..., 10:].argmax(dim=1) == 3).all()
    assert (volume[:, 5, :, :5] == 0).all()


def test_correlation_volume_shape_error() -> None:
    with pytest.raises(ShapeError, match="one shape"):
        correlation_volume(torch.zeros(1, 2, 3, 4), torch.zeros(1, 3, 3, 4), 2)


def test_sample_along_rows_integer_and_fraction() -> None:
    feat = torch.arange(6.0).view(1, 1, 1, 6)
    x_src = torch.tensor([[[[0.0, 0.5, 2.0, 4.25, 5.0, -1.0]]]])
    out = sample_along_rows(feat, x_src)
    assert out.shape == (1, 1, 1, 1, 6)
    assert out.flatten().tolist() == pytest.approx([0.0, 0.5, 2.0, 4.25, 5.0, 0.0])


def test_correlate_at_integer_disparities_matches_volume() -> None:
    g = torch.Generator().manual_seed(1)
    left, right = torch.randn(2, 4, 3, 12, generator=g), torch.randn(2, 4, 3, 12, generator=g)
    volume = correlation_volume(left, right, 5)
    d = torch.arange(5.0).view(1, 5, 1, 1).expand(2, 5, 3, 12)
    assert torch.allclose(correlate_at_disparities(left, right, d), volume, atol=1e-6)


def test_correlate_gradcheck() -> None:
    g = torch.Generator().manual_seed(2)
    left = torch.randn(1, 2, 2, 6, generator=g, dtype=torch.float64, requires_grad=True)
    right = torch.randn(1, 2, 2, 6, generator=g, dtype=torch.float64, requires_grad=True)
    d = (torch.rand(1, 3, 2, 6, generator=g, dtype=torch.float64) * 3 + 0.1).requires_grad_()
    assert torch.autograd.gradcheck(correlate_at_disparities, (left, right, d))


def test_normalized_correlation_is_scaled_cosine() -> None:
    corr = Correlation("normalized", temperature_init=10.0)
    f = torch.randn(1, 4, 2, 3)
    assert torch.allclose(corr.volume(f, 2 * f, 1), torch.full((1, 1, 2, 3), 10.0), atol=1e-5)
    assert Correlation("mean").volume(f, f, 1).shape == (1, 1, 2, 3)
    with pytest.raises(ValueError, match="'normalized' or 'mean'"):
        Correlation("dot")


@pytest.mark.parametrize("k", [0, 3, 6])
def test_soft_argmin_of_one_hot(k: int) -> None:
    score = torch.full((2, 7, 3, 4), -50.0)
    score[:, k] = 50.0
    assert torch.allclose(soft_argmin(score), torch.full((2, 1, 3, 4), float(k)))
    candidates = torch.linspace(0.0, 3.0, 7)
    assert torch.allclose(soft_argmin(score, candidates), torch.full((2, 1, 3, 4), 0.5 * k))


def test_soft_argmin_shape_error() -> None:
    with pytest.raises(ShapeError, match=r"\(N, D, H, W\)"):
        soft_argmin(torch.zeros(3, 4))


def test_upsample_disparity_scales_values() -> None:
    d = torch.full((1, 1, 4, 5), 2.0)
    up = upsample_disparity(d, (16, 20))
    assert up.shape == (1, 1, 16, 20)
    assert torch.allclose(up, torch.full_like(up, 8.0))


def test_initial_samples_stratified_and_seeded() -> None:
    like = torch.zeros(2, 1, 3, 4)
    fixed = initial_samples(like, 4, 8.0, random=False)
    assert fixed[0, :, 0, 0].tolist() == [1.0, 3.0, 5.0, 7.0]
    a = initial_samples(like, 4, 8.0, random=True, generator=torch.Generator().manual_seed(5))
    b = initial_samples(like, 4, 8.0, random=True, generator=torch.Generator().manual_seed(5))
    assert torch.equal(a, b)
    k = torch.arange(4.0).view(1, 4, 1, 1)
    assert ((a >= 2 * k) & (a <= 2 * (k + 1))).all()


def test_propagate_vertical_and_error() -> None:
    s = torch.arange(3.0).view(1, 1, 3, 1)
    out = propagate(s, 3, "vertical")
    assert out.shape == (1, 1, 3, 3, 1)
    assert out[0, 0, :, :, 0].tolist() == [[0.0, 0.0, 1.0], [0.0, 1.0, 2.0], [1.0, 2.0, 2.0]]
    with pytest.raises(ValueError, match="horizontal"):
        propagate(s, 3, "diagonal")
