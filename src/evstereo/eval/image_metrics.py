"""Image quality against a reference: PSNR and SSIM (scikit-image's definitions)."""

from __future__ import annotations

import numpy as np

from evstereo.errors import ShapeError


def image_quality(reference: np.ndarray, image: np.ndarray) -> dict[str, float]:
    """PSNR (dB) and SSIM of ``image`` against ``reference``.

    Args:
        reference, image: ``(H, W)`` gray or ``(H, W, 3)`` RGB, float in ``[0, 1]``, one shape.

    Returns:
        ``{"psnr": ..., "ssim": ...}``; SSIM is the mean over channels for RGB; PSNR is
        ``inf`` for identical images.

    Examples:
        >>> a = np.linspace(0, 1, 64 * 64).reshape(64, 64)
        >>> image_quality(a, a)["ssim"]
        1.0
    """
    from skimage.metrics import peak_signal_noise_ratio, structural_similarity

    reference = np.asarray(reference, dtype=np.float64)
    image = np.asarray(image, dtype=np.float64)
    if reference.shape != image.shape or reference.ndim not in (2, 3):
        raise ShapeError(
            f"reference and image must share one (H, W) or (H, W, 3) shape, got "
            f"{reference.shape} and {image.shape}"
        )
    channel_axis = -1 if reference.ndim == 3 else None
    with np.errstate(divide="ignore"):
        psnr = float(peak_signal_noise_ratio(reference, image, data_range=1.0))
    return {
        "psnr": psnr,
        "ssim": float(
            structural_similarity(reference, image, channel_axis=channel_axis, data_range=1.0)
        ),
    }
