"""Modulated deformable convolution through torchvision's compiled kernel, without importing
torchvision's Python package where no gradient is needed.

``import torchvision`` costs seconds (its ``ops`` package pulls in torch's compiler stack:
``torch._dynamo``, ``torch._inductor``, sympy), while the kernel itself is one shared library
that registers ``torch.ops.torchvision.deform_conv2d``. Prediction only runs the kernel
forward, so :func:`deform_conv2d` loads that library alone when no input needs a gradient;
with gradients (training) it calls ``torchvision.ops.deform_conv2d``, whose import registers the
backward pass. Both run the same kernel, so the outputs are the same bits.
"""

from __future__ import annotations

import functools
import importlib.machinery
import importlib.util
from pathlib import Path

import torch

_KERNEL_LIBRARIES = ("_C_stable", "_C")
"""torchvision's compiled-ops library, by the names its releases have used."""


@functools.lru_cache(maxsize=1)
def _forward_kernel_loaded() -> bool:
    """Load torchvision's compiled ops without its Python package; false when it cannot."""
    if hasattr(torch.ops.torchvision, "deform_conv2d"):
        return True
    spec = importlib.util.find_spec("torchvision")  # finds the package without running it
    if spec is None or not spec.submodule_search_locations:
        return False
    folder = Path(next(iter(spec.submodule_search_locations)))
    for name in _KERNEL_LIBRARIES:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            library = folder / f"{name}{suffix}"
            if library.is_file():
                try:
                    torch.ops.load_library(str(library))
                except OSError:
                    continue
                return hasattr(torch.ops.torchvision, "deform_conv2d")
    return False


def deform_conv2d(
    x: torch.Tensor,
    offset: torch.Tensor,
    weight: torch.Tensor,
    *,
    mask: torch.Tensor,
    padding: int,
    dilation: int,
) -> torch.Tensor:
    """Modulated deformable convolution, stride 1, no bias.

    Args:
        x: ``(N, C_in, H, W)`` input.
        offset: ``(N, 2 * G * k * k, H, W)`` sampling offsets of ``G`` deformable groups.
        weight: ``(C_out, C_in, k, k)`` kernel.
        mask: ``(N, G * k * k, H, W)`` modulation in [0, 1].
        padding, dilation: of the kernel, pixels.

    Returns:
        ``(N, C_out, H, W)`` (for ``padding = dilation * (k - 1) / 2``).
    """
    if x.dtype not in (torch.float32, torch.float64) or offset.dtype != x.dtype:
        # torchvision's CPU kernels take float32/float64 only (no bfloat16, e.g. under autocast)
        x, offset, weight, mask = (t.float() for t in (x, offset, weight, mask))
    needs_grad = torch.is_grad_enabled() and any(t.requires_grad for t in (x, offset, weight, mask))
    if needs_grad or not _forward_kernel_loaded():
        from torchvision.ops import deform_conv2d as with_autograd  # heavy: training only

        return with_autograd(x, offset, weight, padding=padding, dilation=dilation, mask=mask)
    k_h, k_w = weight.shape[-2:]
    groups = offset.shape[1] // (2 * k_h * k_w)
    bias = torch.zeros(weight.shape[0], device=x.device, dtype=x.dtype)
    return torch.ops.torchvision.deform_conv2d(
        x,
        weight,
        offset,
        mask,
        bias,
        1,
        1,
        padding,
        padding,
        dilation,
        dilation,
        x.shape[1] // weight.shape[1],
        groups,
        True,
    )
