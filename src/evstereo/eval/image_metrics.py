"""Image quality against a reference: PSNR and SSIM (scikit-image's definitions), and the PSNR
of the luminance alone (what a monochrome event camera can restore)."""

from __future__ import annotations

import numpy as np

from evstereo.errors import ShapeError

LUMA_WEIGHTS = np.array([0.299, 0.587, 0.114])
"""Rec. 601 weights of the luminance ``Y`` of an RGB image (as :func:`evstereo.apps.deblur`)."""


def _psnr(reference: np.ndarray, image: np.ndarray, mask: np.ndarray | None) -> float:
    error = (reference - image) ** 2
    mse = float(error.mean() if mask is None else error[mask].mean())
    return float("inf") if mse == 0 else float(10.0 * np.log10(1.0 / mse))


def image_quality(
    reference: np.ndarray, image: np.ndarray, mask: np.ndarray | None = None
) -> dict[str, float]:
    """PSNR (dB) and SSIM of ``image`` against ``reference``, and the luminance PSNR.

    Args:
        reference, image: ``(H, W)`` gray or ``(H, W, 3)`` RGB, float in ``[0, 1]``, one shape.
        mask: ``(H, W)`` bool, the pixels scored (PSNR over them, SSIM the mean of the SSIM
            map over them); None: every pixel (SSIM as scikit-image averages it).

    Returns:
        ``{"psnr": ..., "ssim": ..., "psnr_y": ...}``: SSIM is the mean over channels for
        RGB; ``psnr_y`` is the PSNR of the Rec. 601 luminance of both (``psnr`` for gray);
        PSNR is ``inf`` for identical images.

    Raises:
        ShapeError: the shapes differ, are not images, or the mask does not match.

    Examples:
        >>> a = np.linspace(0, 1, 64 * 64).reshape(64, 64)
        >>> image_quality(a, a)["ssim"]
        1.0
        >>> rgb = np.stack([a, 1 - a, a], axis=-1)  # a chroma change of equal luminance
        >>> q = image_quality(rgb, rgb[:, :, [1, 0, 2]] * 0 + rgb @ LUMA_WEIGHTS[:, None])
        >>> bool(q["psnr_y"] > 100), bool(q["psnr"] < 20)
        (True, True)
    """
    from skimage.metrics import structural_similarity

    reference = np.asarray(reference, dtype=np.float64)
    image = np.asarray(image, dtype=np.float64)
    if reference.shape != image.shape or reference.ndim not in (2, 3):
        raise ShapeError(
            f"reference and image must share one (H, W) or (H, W, 3) shape, got "
            f"{reference.shape} and {image.shape}"
        )
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != reference.shape[:2] or not mask.any():
            raise ShapeError(
                f"mask must be a non-empty (H, W) = {reference.shape[:2]} bool map, got "
                f"shape {mask.shape}"
            )
    channel_axis = -1 if reference.ndim == 3 else None
    mean_ssim, ssim_map = structural_similarity(
        reference, image, channel_axis=channel_axis, data_range=1.0, full=True
    )
    if ssim_map.ndim == 3:
        ssim_map = ssim_map.mean(axis=-1)
    luma = (lambda x: x @ LUMA_WEIGHTS) if reference.ndim == 3 else (lambda x: x)
    return {
        "psnr": _psnr(reference, image, mask),
        "ssim": float(mean_ssim if mask is None else ssim_map[mask].mean()),
        "psnr_y": _psnr(luma(reference), luma(image), mask),
    }


def luminance_only_bound(blurred: np.ndarray, sharp: np.ndarray, gamma: float = 2.2) -> np.ndarray:
    """The best image a method can give that restores the luminance only and keeps the
    blurred frame's colour ratios, as EDI with a monochrome event camera does: the sharp frame's
    linear luminance with the blurred frame's per-pixel colour ratios.

    Args:
        blurred, sharp: ``(H, W, 3)`` float in ``[0, 1]``, encoded ``linear^(1/gamma)``.

    Returns:
        ``(H, W, 3)`` float32 in ``[0, 1]``.

    Examples:
        >>> b = np.full((2, 2, 3), 0.5)
        >>> s = np.full((2, 2, 3), 0.7)
        >>> bool(np.allclose(luminance_only_bound(b, s), 0.7))  # a gray scene: exact
        True
    """
    b = np.power(np.clip(np.asarray(blurred, dtype=np.float64), 0.0, 1.0), gamma)
    s = np.power(np.clip(np.asarray(sharp, dtype=np.float64), 0.0, 1.0), gamma)
    if b.shape != s.shape or b.ndim != 3 or b.shape[2] != 3:
        raise ShapeError(
            f"blurred and sharp must be (H, W, 3) of one shape, got {b.shape}, {s.shape}"
        )
    ratio = (s @ LUMA_WEIGHTS) / np.maximum(b @ LUMA_WEIGHTS, 1e-12)
    return np.power(np.clip(b * ratio[..., None], 0.0, 1.0), 1.0 / gamma).astype(np.float32)
