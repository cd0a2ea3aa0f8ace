"""Bfloat16 inference of the learned reconstructors: same images as float32 to bfloat16's
precision, float32 out, errors for unknown precisions."""

from __future__ import annotations

import pytest
import torch

from evstereo.errors import ConfigError
from evstereo.recon import build
from evstereo.recon.base import PRECISIONS


def _stream(rec, voxels: torch.Tensor) -> torch.Tensor:
    rec.reset()
    return torch.stack([rec.step(v) for v in voxels])


@pytest.mark.parametrize("name", ["firenet", "e2vid"])
def test_bfloat16_follows_float32(name: str) -> None:
    torch.manual_seed(0)
    voxels = torch.randn(4, 5, 24, 31) * 0.5
    exact = _stream(build(name, pretrained=True), voxels)
    fast_rec = build(name, pretrained=True, precision="bfloat16")
    fast = _stream(fast_rec, voxels)
    assert fast_rec.precision == "bfloat16"
    assert next(fast_rec.net.parameters()).dtype == torch.bfloat16
    assert fast.dtype == torch.float32 and fast.shape == exact.shape
    assert fast.is_contiguous()
    # bfloat16 keeps 8 mantissa bits: images in [0, 1] agree to about 1e-2, not exactly
    error = (fast - exact).abs()
    assert float(error.max()) < 0.05
    assert float(error.mean()) < 5e-3
    assert float(error.max()) > 0.0  # it did run in lower precision


def test_float32_is_the_default() -> None:
    rec = build("firenet", pretrained=False)
    assert rec.precision == "float32"
    assert next(rec.net.parameters()).dtype == torch.float32


def test_unknown_precision_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"unknown precision 'float16'; known: float32, bfloat16"):
        build("firenet", pretrained=False, precision="float16")
    assert set(PRECISIONS) == {"float32", "bfloat16"}


def test_filter_ignores_precision() -> None:
    assert build("filter", precision="bfloat16").name == "filter"
