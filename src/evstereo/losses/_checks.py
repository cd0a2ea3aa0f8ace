"""Shape checks and the masked mean shared by the loss terms (internal)."""

from __future__ import annotations

import torch

from evstereo.errors import ShapeError


def check_image(image: torch.Tensor, name: str) -> None:
    """Raise :class:`ShapeError` unless ``image`` is a floating ``(N, C, H, W)`` tensor."""
    if not isinstance(image, torch.Tensor):
        raise ShapeError(f"{name} must be a torch.Tensor (N, C, H, W), got {type(image).__name__}")
    if image.ndim != 4:
        raise ShapeError(f"{name} must be (N, C, H, W), got shape {tuple(image.shape)}")
    if not image.is_floating_point():
        raise ShapeError(f"{name} must be a floating tensor, got dtype {image.dtype}")


def check_disparity(disparity: torch.Tensor, name: str) -> None:
    """Raise :class:`ShapeError` unless ``disparity`` is a floating ``(N, 1, H, W)`` tensor."""
    if isinstance(disparity, torch.Tensor) and disparity.ndim != 4:
        raise ShapeError(f"{name} must be (N, 1, H, W), got shape {tuple(disparity.shape)}")
    check_image(disparity, name)
    if disparity.shape[1] != 1:
        raise ShapeError(f"{name} must be (N, 1, H, W), got shape {tuple(disparity.shape)}")


def check_same_grid(a: torch.Tensor, b: torch.Tensor, name_a: str, name_b: str) -> None:
    """Raise :class:`ShapeError` unless ``a`` and ``b`` share ``N``, ``H`` and ``W``."""
    if a.shape[0] != b.shape[0] or a.shape[2:] != b.shape[2:]:
        raise ShapeError(
            f"{name_a} {tuple(a.shape)} and {name_b} {tuple(b.shape)} must share N, H and W"
        )


def check_mask(mask: torch.Tensor | None, like: torch.Tensor, name: str) -> None:
    """Raise :class:`ShapeError` unless ``mask`` is ``None`` or ``(N, 1, H, W)`` like ``like``."""
    if mask is None:
        return
    if not isinstance(mask, torch.Tensor) or mask.ndim != 4 or mask.shape[1] != 1:
        shape = tuple(mask.shape) if isinstance(mask, torch.Tensor) else type(mask).__name__
        raise ShapeError(f"{name} must be a (N, 1, H, W) tensor, got {shape}")
    check_same_grid(mask, like, name, "its disparity")


def masked_mean(values: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    """Mean of ``values`` ``(N, C, H, W)`` over the pixels where ``mask`` ``(N, 1, H, W)`` is true.

    Pixel-weighted over the whole batch: ``sum(M * v) / (C * sum(M))``. An empty mask gives 0
    (still attached to the graph, with a zero gradient).
    """
    if mask is None:
        return values.mean()
    weight = mask.to(values.dtype)
    count = weight.sum() * values.shape[1]
    return (values * weight).sum() / count.clamp_min(1.0)
