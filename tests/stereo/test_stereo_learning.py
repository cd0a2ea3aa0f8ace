"""A learnability check: a few dozen supervised steps on a shifted random texture.

The pair is a smooth random texture and the same texture shifted by 3 px (so ``D^l = 3``
everywhere). A constant shift can in principle be learned as a bias; the check still catches
nets whose gradients do not reach the disparity (broken soft-argmin, detached refinement, a
collapsed cost volume). Each net takes a few seconds on one thread.
"""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from evstereo.stereo import build

SHIFT_PX = 3
MARGIN = 8  # columns on the left without a match in the right view


def _pair(generator: torch.Generator, n: int = 2, height: int = 32, width: int = 48):
    texture = torch.rand(n, 1, height // 2, (width + 8) // 2, generator=generator)
    texture = F.interpolate(texture, scale_factor=2, mode="bilinear", align_corners=False)
    left = texture[..., :width]  # left(x) = right(x - 3)
    right = texture[..., SHIFT_PX : SHIFT_PX + width]
    return left, right


def _epe(net, left, right) -> float:
    net.eval()
    with torch.no_grad():
        disparity = net(left, right).disparity[..., MARGIN:]
    net.train()
    return float((disparity - SHIFT_PX).abs().mean())


@pytest.mark.parametrize("name", ["aanet", "deeppruner"])
def test_supervised_steps_reduce_epe(tiny, name: str) -> None:
    torch.manual_seed(0)
    data = torch.Generator().manual_seed(0)
    net = build(tiny(name))
    optimizer = torch.optim.Adam(net.parameters(), lr=2e-3)
    held_out = _pair(torch.Generator().manual_seed(99))
    before = _epe(net, *held_out)
    for _ in range(40):
        left, right = _pair(data)
        out = net(left, right)
        target = torch.full_like(out.disparity[..., MARGIN:], float(SHIFT_PX))
        loss = sum(F.smooth_l1_loss(d[..., MARGIN:], target) for d in out.pyramid)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    after = _epe(net, *held_out)
    assert after < 0.5 * before, (before, after)
    assert after < 1.5, (before, after)
