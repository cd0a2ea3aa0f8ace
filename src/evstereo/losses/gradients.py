"""Image gradients by forward differences and the gradient magnitude.

Both keep the input's shape so that gradient maps can be warped and compared pixel for pixel.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from evstereo.losses._checks import check_image


def image_gradients(image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Forward differences along x and y, zero in the last column and row.

    ``gx(x, y) = I(x + 1, y) - I(x, y)`` and ``gy(x, y) = I(x, y + 1) - I(x, y)``, with
    ``gx = 0`` in the last column and ``gy = 0`` in the last row (replicate border), per channel.

    Args:
        image: ``(N, C, H, W)`` float tensor.

    Returns:
        ``(gx, gy)``, each ``(N, C, H, W)``, same dtype (intensity units per pixel).

    Examples:
        >>> gx, gy = image_gradients(torch.tensor([[[[0.0, 1.0, 3.0]]]]))
        >>> gx.flatten().tolist(), gy.flatten().tolist()
        ([1.0, 2.0, 0.0], [0.0, 0.0, 0.0])
    """
    check_image(image, "image")
    gx = F.pad(image[..., :, 1:] - image[..., :, :-1], (0, 1, 0, 0))
    gy = F.pad(image[..., 1:, :] - image[..., :-1, :], (0, 0, 0, 1))
    return gx, gy


def gradient_magnitude(image: torch.Tensor) -> torch.Tensor:
    """Gradient magnitude ``|grad I| = sqrt(gx^2 + gy^2)`` from :func:`image_gradients`.

    Exactly 0 where both differences vanish, with a zero (not NaN) derivative there.

    Args:
        image: ``(N, C, H, W)`` float tensor.

    Returns:
        ``(N, C, H, W)`` non-negative tensor, same dtype.

    Examples:
        >>> gradient_magnitude(torch.tensor([[[[0.0, 3.0], [4.0, 0.0]]]])).flatten().tolist()
        [5.0, 3.0, 4.0, 0.0]
    """
    gx, gy = image_gradients(image)
    squared = gx * gx + gy * gy
    positive = squared > 0
    # Double where: the sqrt never sees 0, so its derivative stays finite.
    safe = torch.where(positive, squared, torch.ones_like(squared))
    return torch.where(positive, safe.sqrt(), torch.zeros_like(squared))
