import math

import pytest
import torch

from evstereo.errors import ConfigError, ShapeError
from evstereo.losses import SmoothnessLoss, edge_aware_smoothness


def test_constant_disparity_is_zero():
    img = torch.rand(2, 3, 5, 6)
    for norm in ("mean", "raw"):
        assert edge_aware_smoothness(torch.full((2, 1, 5, 6), 4.0), img, normalisation=norm) == 0


def test_step_hand_values():
    d = torch.tensor([[[[0.0, 0.0, 1.0, 1.0]]]])
    flat = torch.zeros(1, 1, 1, 4)
    assert edge_aware_smoothness(d, flat, normalisation="raw").item() == pytest.approx(1 / 3)
    # mean 0.5: d* = [0, 0, 2, 2]
    assert edge_aware_smoothness(d, flat).item() == pytest.approx(2 / 3, rel=1e-5)
    edge = torch.tensor([[[[0.0, 0.0, 1.0, 1.0]]]])
    got = edge_aware_smoothness(d, edge, normalisation="raw").item()
    assert got == pytest.approx(math.exp(-1) / 3)


def test_vertical_step_and_channel_mean():
    d = torch.tensor([[[[0.0], [2.0]]]])  # (1, 1, 2, 1): only a y difference
    img = torch.zeros(1, 2, 2, 1)
    img[0, 1, 1, 0] = 2.0  # |dy I| per channel: 0 and 2 -> mean 1
    assert edge_aware_smoothness(d, img, normalisation="raw").item() == pytest.approx(
        2 * math.exp(-1)
    )


def test_mean_normalisation_is_scale_invariant():
    gen = torch.Generator().manual_seed(0)
    d = torch.rand(1, 1, 6, 7, generator=gen) + 0.5
    img = torch.rand(1, 1, 6, 7, generator=gen)
    a = edge_aware_smoothness(d, img)
    b = edge_aware_smoothness(5 * d, img)
    assert a.item() == pytest.approx(b.item(), rel=1e-5)
    raw = edge_aware_smoothness(5 * d, img, normalisation="raw")
    assert raw.item() == pytest.approx(
        5 * edge_aware_smoothness(d, img, normalisation="raw").item()
    )


def test_gradcheck():
    gen = torch.Generator().manual_seed(1)
    d = (torch.rand(1, 1, 4, 5, generator=gen, dtype=torch.float64) + 1).requires_grad_()
    img = torch.rand(1, 1, 4, 5, generator=gen, dtype=torch.float64).requires_grad_()
    assert torch.autograd.gradcheck(lambda a, b: edge_aware_smoothness(a, b), (d, img))


def test_module_equals_function_and_errors():
    d, img = torch.rand(1, 1, 4, 4) + 1, torch.rand(1, 3, 4, 4)
    assert SmoothnessLoss(normalisation="raw")(d, img) == edge_aware_smoothness(
        d, img, normalisation="raw"
    )
    with pytest.raises(ConfigError, match="unknown smoothness normalisation 'max'"):
        SmoothnessLoss(normalisation="max")
    with pytest.raises(
        ShapeError, match=r"disparity must be \(N, 1, H, W\), got shape \(1, 2, 4, 4\)"
    ):
        edge_aware_smoothness(torch.rand(1, 2, 4, 4), img)
    with pytest.raises(ShapeError, match="must share N, H and W"):
        edge_aware_smoothness(d, torch.rand(1, 3, 4, 5))
