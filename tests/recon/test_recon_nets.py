"""Tests of the E2VID and FireNet nets: shapes, bounds, recurrence, parameters."""

from __future__ import annotations

import pytest
import torch

from evstereo.errors import ConfigError, ShapeError
from evstereo.recon import E2VID, E2VIDConfig, FireNet, FireNetConfig, build

TINY_E2VID = E2VIDConfig(base_channels=4, num_encoders=2)


@pytest.mark.parametrize(
    "net",
    [
        FireNet(config=FireNetConfig(base_channels=4)),
        E2VID(config=TINY_E2VID),
        E2VID(config=E2VIDConfig(base_channels=4, num_encoders=3, recurrent="convgru")),
    ],
    ids=["firenet", "e2vid-lstm", "e2vid-gru"],
)
@pytest.mark.parametrize("size", [(13, 21), (8, 8), (1, 3)])
def test_forward_shapes_and_bounds_any_size(net, size) -> None:
    torch.manual_seed(0)
    voxel = torch.randn(2, 5, *size)
    image, state = net(voxel, None)
    assert image.shape == (2, 1, *size)
    assert image.dtype == torch.float32
    assert torch.isfinite(image).all()
    assert image.min() >= 0 and image.max() <= 1
    image2, _ = net(voxel, state)
    assert image2.shape == image.shape


@pytest.mark.parametrize("name", ["firenet", "e2vid"])
def test_forward_is_pure_and_recurrence_matters(name) -> None:
    torch.manual_seed(0)
    overrides = (
        {"base_channels": 4} if name == "firenet" else {"base_channels": 4, "num_encoders": 2}
    )
    net = build(name, pretrained=False, **overrides).net
    voxel = torch.randn(1, 5, 9, 11)
    with torch.no_grad():
        first, state = net(voxel, None)
        again, _ = net(voxel, None)
        second, _ = net(voxel, state)
    torch.testing.assert_close(first, again)  # forward keeps no state
    assert (first - second).abs().max() > 1e-6  # the state changes the output


@pytest.mark.parametrize("name", ["firenet", "e2vid"])
def test_reconstructor_step_reset(name) -> None:
    torch.manual_seed(0)
    overrides = (
        {"base_channels": 4} if name == "firenet" else {"base_channels": 4, "num_encoders": 2}
    )
    rec = build(name, pretrained=False, **overrides)
    voxel = torch.randn(5, 10, 12)  # (B, H, W) is accepted
    first = rec.step(voxel)
    second = rec.step(voxel)
    assert first.shape == (1, 1, 10, 12)
    assert (first - second).abs().max() > 1e-6
    rec.reset()
    torch.testing.assert_close(rec.step(voxel), first)
    with pytest.raises(ShapeError, match="call reset"):
        rec.step(torch.randn(5, 11, 12))


def test_forward_and_backward_tiny() -> None:
    torch.manual_seed(0)
    net = E2VID(config=TINY_E2VID)
    voxel = torch.randn(1, 5, 9, 10)
    image, state = net(voxel, None)
    image, _ = net(voxel, state)  # two steps: gradients flow through time
    image.mean().backward()
    grads = [p.grad for p in net.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert net.head.conv.weight.grad.abs().sum() > 0


def test_parameter_counts() -> None:
    firenet = FireNet().num_parameters()
    assert abs(firenet - 38_000) <= 0.15 * 38_000, firenet
    assert firenet == 37_777  # 3x3 head, two ConvGRUs, two residual blocks, 1x1 prediction
    e2vid = E2VID().num_parameters()
    assert 9_000_000 <= e2vid <= 12_000_000, e2vid  # the paper's "about 10M"
    assert e2vid == 10_710_401


def test_wrong_voxel_shapes() -> None:
    net = FireNet(config=FireNetConfig(base_channels=2))
    with pytest.raises(ShapeError, match="num_bins=5"):
        net(torch.zeros(1, 3, 4, 4), None)
    with pytest.raises(ShapeError, match=r"\(N, B, H, W\)"):
        net(torch.zeros(4, 4), None)
    with pytest.raises(ShapeError, match="floating-point"):
        net(torch.zeros(1, 5, 4, 4, dtype=torch.int64), None)
    _, state = net(torch.zeros(1, 5, 4, 4), None)
    with pytest.raises(ShapeError, match="firenet state"):
        net(torch.zeros(1, 5, 4, 6), state)
    e2vid = E2VID(config=TINY_E2VID)
    _, state = e2vid(torch.zeros(1, 5, 8, 8), None)
    with pytest.raises(ShapeError, match="e2vid state"):
        e2vid(torch.zeros(1, 5, 16, 8), state)


def test_bad_configs() -> None:
    with pytest.raises(ConfigError, match="kernel_size must be a positive odd"):
        E2VIDConfig(kernel_size=4)
    with pytest.raises(ConfigError, match="base_channels must be positive"):
        FireNetConfig(base_channels=0)
    with pytest.raises(ConfigError, match="convlstm"):
        E2VIDConfig(recurrent="lstm")  # type: ignore[arg-type]
