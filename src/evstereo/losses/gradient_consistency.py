"""Gradient structure consistency L_gd between the intensity and the event modality.

The intensity image and the rough image from events (or any event modality) do not share
brightness, but their edges line up once the right view is warped by the right disparity. So the
gradient maps are compared with SSIM, which looks at local structure (means, contrast and
correlation) rather than at raw values.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal

import torch
import torch.nn.functional as F
from torch import nn

from evstereo.errors import ConfigError, ShapeError
from evstereo.geometry import sample_at_offset
from evstereo.losses._checks import (
    check_disparity,
    check_image,
    check_mask,
    check_same_grid,
    masked_mean,
)
from evstereo.losses.gradients import gradient_magnitude, image_gradients
from evstereo.losses.occlusion import occlusion_mask
from evstereo.losses.ssim import ssim

if TYPE_CHECKING:
    from evstereo.losses.terms import TermInputs

GradientForm = Literal["magnitude", "direction"]
_FORMS = ("magnitude", "direction")


GD_SCALES: tuple[int, ...] = (1,)
"""The default scales of L_gd (the paper's single scale), shared by the function, the module and
:class:`~evstereo.losses.LossConfig`."""


def _gradient_maps(image: torch.Tensor, form: str) -> list[torch.Tensor]:
    if form == "magnitude":
        return [gradient_magnitude(image)]
    if form == "direction":
        return list(image_gradients(image))
    raise ConfigError(f"unknown gradient_form {form!r}; known: {list(_FORMS)}")


def _view_error(
    reference: list[torch.Tensor], warped: list[torch.Tensor], ssim_kwargs: dict
) -> torch.Tensor:
    """(1 - SSIM) / 2 averaged over the gradient maps (one for magnitude, x and y otherwise)."""
    maps = [(1.0 - ssim(a, b, **ssim_kwargs)) / 2.0 for a, b in zip(reference, warped, strict=True)]
    return torch.stack(maps).mean(dim=0)  # (N, C, H, W)


def gradient_consistency(
    left: torch.Tensor,
    right: torch.Tensor,
    disparity_left: torch.Tensor,
    disparity_right: torch.Tensor | None = None,
    *,
    rho: float = 1.0,
    threshold_px: float = 2.0,
    gradient_form: GradientForm = "magnitude",
    use_occlusion_mask: bool = True,
    masks: tuple[torch.Tensor, torch.Tensor] | None = None,
    window: int = 11,
    sigma: float = 1.5,
    c1: float = 0.01**2,
    c2: float = 0.03**2,
    padding: str = "replicate",
) -> torch.Tensor:
    """Gradient structure consistency L_gd, one scale, both views.

    With G the gradient map (``"magnitude"``: G = sqrt(dx^2 + dy^2), as in the authors' code;
    ``"direction"``: dx and dy compared separately and the two SSIM errors averaged), computed
    on each image's own grid and then warped (bilinear) into the other view:

        e^l(x) = (1 - SSIM(G(I^l), rho * W_{r->l}[G(I^r); D^l])(x)) / 2
        e^r(x) = (1 - SSIM(rho * G(I^r), W_{l->r}[G(I^l); D^r])(x)) / 2
        L_gd   = ( sum_x M^l e^l / sum_x M^l  +  sum_x M^r e^r / sum_x M^r ) / 2

    where ``W_{r->l}[f; D^l](x) = f(x - D^l(x))``, ``W_{l->r}[f; D^r](x) = f(x + D^r(x))`` and
    ``M`` is the pixel's warp validity (match inside the other image) AND its non-occlusion mask
    from :func:`occlusion_mask` (threshold ``t``, no gradient). Each view's error is averaged
    over its kept pixels of the whole batch (and channels); the two views are averaged, so the
    term stays in [0, 1]. Without ``disparity_right`` only the left view is used, with no
    occlusion mask. Images with different channel counts (RGB against a 1-channel
    reconstruction) are both reduced to their channel mean first.

    Args:
        left: ``(N, C, H, W)`` intensity image I^l in [0, 1].
        right: ``(N, C', H, W)`` right-view event modality I^r (a reconstruction or a voxel grid).
        disparity_left: ``(N, 1, H, W)`` D^l in pixels.
        disparity_right: ``(N, 1, H, W)`` D^r in pixels, or ``None`` for the left view only.
        rho: scale of the event modality's gradient (1 synthetic, 1.5 real data in the paper).
        threshold_px: left-right check threshold ``t``.
        gradient_form: ``"magnitude"`` (default) or ``"direction"``.
        use_occlusion_mask: drop occluded pixels (the paper; the authors' code does not).
        masks: precomputed ``(M^l, M^r)`` visibility masks ``(N, 1, H, W)`` replacing the check.
        window, sigma, c1, c2, padding: SSIM settings (see :func:`ssim`).

    Returns:
        Scalar tensor in [0, 1]; 0 when the warped gradients match exactly everywhere.

    Examples:
        >>> img = torch.rand(1, 1, 16, 16)
        >>> d = torch.zeros(1, 1, 16, 16)
        >>> gradient_consistency(img, img, d, d).item() < 1e-6
        True
    """
    check_image(left, "left")
    check_image(right, "right")
    check_disparity(disparity_left, "disparity_left")
    check_same_grid(left, right, "left", "right")
    check_same_grid(left, disparity_left, "left", "disparity_left")
    if disparity_right is not None:
        check_disparity(disparity_right, "disparity_right")
        check_same_grid(left, disparity_right, "left", "disparity_right")
    if masks is not None:
        if disparity_right is None:
            raise ShapeError("masks were given without disparity_right; pass both or neither")
        check_mask(masks[0], disparity_left, "masks[0]")
        check_mask(masks[1], disparity_left, "masks[1]")
    if left.shape[1] != right.shape[1]:
        left = left.mean(dim=1, keepdim=True)
        right = right.mean(dim=1, keepdim=True)
    ssim_kwargs = {"window": window, "sigma": sigma, "c1": c1, "c2": c2, "padding": padding}

    grads_left = _gradient_maps(left, gradient_form)
    grads_right = [rho * g for g in _gradient_maps(right, gradient_form)]

    # Border padding: samples beyond the edge repeat it instead of a zero band that would
    # leak into the SSIM windows of the valid pixels nearby (they are masked out anyway).
    warped_lr = [sample_at_offset(g, -disparity_left, padding_mode="border") for g in grads_right]
    valid_left = warped_lr[0][1]
    error_left = _view_error(grads_left, [w for w, _ in warped_lr], ssim_kwargs)
    if disparity_right is None:
        return masked_mean(error_left, valid_left)

    if masks is None and use_occlusion_mask:
        masks = occlusion_mask(disparity_left, disparity_right, threshold_px)
    warped_rl = [sample_at_offset(g, disparity_right, padding_mode="border") for g in grads_left]
    valid_right = warped_rl[0][1]
    error_right = _view_error(grads_right, [w for w, _ in warped_rl], ssim_kwargs)
    if masks is not None:
        valid_left = valid_left & masks[0].bool()
        valid_right = valid_right & masks[1].bool()
    return 0.5 * (masked_mean(error_left, valid_left) + masked_mean(error_right, valid_right))


def downsample_pair(
    image: torch.Tensor, disparity: torch.Tensor | None, scale: int
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Area-downsample an image and its disparity by ``scale``; the disparity is divided by it.

    Returns ``(N, C, H // scale, W // scale)`` and ``(N, 1, H // scale, W // scale)`` tensors
    (the disparity in pixels of the smaller grid), or the inputs unchanged when ``scale == 1``.
    """
    if scale == 1:
        return image, disparity
    H, W = image.shape[-2:]
    size = (H // scale, W // scale)
    if min(size) < 1:
        raise ShapeError(f"scale {scale} is too large for an image of {H}x{W} pixels")
    small = F.interpolate(image, size=size, mode="area")
    if disparity is None:
        return small, None
    return small, F.interpolate(disparity, size=size, mode="area") / scale


def gradient_consistency_multiscale(
    left: torch.Tensor,
    right: torch.Tensor,
    disparity_left: torch.Tensor,
    disparity_right: torch.Tensor | None = None,
    *,
    scales: Sequence[int] = GD_SCALES,
    scale_weights: Sequence[float] | None = None,
    rho: float = 1.0,
    threshold_px: float = 2.0,
    gradient_form: GradientForm = "magnitude",
    use_occlusion_mask: bool = True,
    **ssim_kwargs,
) -> torch.Tensor:
    """L_gd averaged over image scales: L = sum_s w_s L_gd(I^l_s, I^r_s, D^l / s, D^r / s) / sum_s w_s.

    At scale ``s`` the images and the disparities are area-downsampled by ``s`` and the
    disparities divided by ``s`` (:func:`downsample_pair`); the gradient maps and SSIM are
    recomputed on the small grid, so an 11-pixel SSIM window at scale 4 spans 44 full-size
    pixels and pulls on disparity errors that a single scale (about ±1–2 px) does not see.
    The visibility masks come from the full-resolution left-right check (threshold ``t``
    pixels), downsampled by majority (a coarse pixel is kept when more than half of its
    pixels are).

    Args:
        left, right, disparity_left, disparity_right: as in :func:`gradient_consistency`.
        scales: positive integer downsampling factors (``(1,)`` is the single-scale loss).
        scale_weights: one weight per scale (default all 1).
        rho, threshold_px, gradient_form, use_occlusion_mask: as in :func:`gradient_consistency`.
        **ssim_kwargs: ``window``, ``sigma``, ``c1``, ``c2``, ``padding``.

    Returns:
        Scalar tensor in [0, 1].

    Examples:
        >>> img = torch.rand(1, 1, 32, 32)
        >>> d = torch.zeros(1, 1, 32, 32)
        >>> gradient_consistency_multiscale(img, img, d, d).item() < 1e-6
        True
    """
    scales = tuple(scales)
    if not scales or any((not isinstance(s, int)) or s < 1 for s in scales):
        raise ConfigError(f"scales must be positive integers, got {scales}")
    weights = tuple(scale_weights) if scale_weights is not None else (1.0,) * len(scales)
    if len(weights) != len(scales) or sum(weights) <= 0 or min(weights) < 0:
        raise ConfigError(
            f"scale_weights must be {len(scales)} non-negative numbers with a positive sum, "
            f"got {weights}"
        )
    check_disparity(disparity_left, "disparity_left")
    masks = None
    if disparity_right is not None and use_occlusion_mask:
        check_disparity(disparity_right, "disparity_right")
        check_same_grid(disparity_left, disparity_right, "disparity_left", "disparity_right")
        masks = occlusion_mask(disparity_left, disparity_right, threshold_px)
    total = disparity_left.new_zeros(())
    for s, w in zip(scales, weights, strict=True):
        left_s, d_left_s = downsample_pair(left, disparity_left, s)
        right_s, d_right_s = downsample_pair(right, disparity_right, s)
        masks_s = None
        if masks is not None:
            masks_s = tuple(downsample_pair(m.to(left.dtype), None, s)[0] > 0.5 for m in masks)
        total = total + w * gradient_consistency(
            left_s,
            right_s,
            d_left_s,
            d_right_s,
            rho=rho,
            threshold_px=threshold_px,
            gradient_form=gradient_form,
            use_occlusion_mask=False,
            masks=masks_s,
            **ssim_kwargs,
        )
    return total / sum(weights)


class GradientConsistencyLoss(nn.Module):
    """Module form of :func:`gradient_consistency_multiscale`; stores the hyper-parameters.

    ``scales=(1,)`` is the paper's single-scale term.

    Examples:
        >>> loss = GradientConsistencyLoss(scales=(1, 2))
        >>> img, d = torch.rand(1, 1, 16, 16), torch.zeros(1, 1, 16, 16)
        >>> loss(img, img, d, d).shape
        torch.Size([])
    """

    def __init__(
        self,
        *,
        rho: float = 1.0,
        threshold_px: float = 2.0,
        scales: Sequence[int] = GD_SCALES,
        scale_weights: Sequence[float] | None = None,
        gradient_form: GradientForm = "magnitude",
        use_occlusion_mask: bool = True,
        window: int = 11,
        sigma: float = 1.5,
        padding: str = "replicate",
    ) -> None:
        super().__init__()
        if gradient_form not in _FORMS:
            raise ConfigError(f"unknown gradient_form {gradient_form!r}; known: {list(_FORMS)}")
        self.rho, self.threshold_px = rho, threshold_px
        self.scales = tuple(scales)
        self.scale_weights = None if scale_weights is None else tuple(scale_weights)
        self.gradient_form, self.use_occlusion_mask = gradient_form, use_occlusion_mask
        self.window, self.sigma, self.padding = window, sigma, padding

    def forward(
        self,
        left: torch.Tensor,
        right: torch.Tensor,
        disparity_left: torch.Tensor,
        disparity_right: torch.Tensor | None = None,
    ) -> torch.Tensor:
        return gradient_consistency_multiscale(
            left,
            right,
            disparity_left,
            disparity_right,
            scales=self.scales,
            scale_weights=self.scale_weights,
            rho=self.rho,
            threshold_px=self.threshold_px,
            gradient_form=self.gradient_form,
            use_occlusion_mask=self.use_occlusion_mask,
            window=self.window,
            sigma=self.sigma,
            padding=self.padding,
        )


def gradient_consistency_term(inputs: TermInputs) -> torch.Tensor:
    """L_gd of the self-supervised objective: :func:`gradient_consistency_multiscale` of both
    views (the right one as :attr:`TermInputs.right_image`) with the loss config's scales, rho,
    threshold, form, mask and SSIM window."""
    cfg = inputs.config
    return gradient_consistency_multiscale(
        inputs.left,
        inputs.right_image,
        inputs.disparity_left,
        inputs.disparity_right,
        scales=cfg.scales,
        rho=cfg.rho,
        threshold_px=cfg.threshold_px,
        gradient_form=cfg.gradient_form,
        use_occlusion_mask=cfg.use_occlusion_mask,
        window=cfg.ssim_window,
        sigma=cfg.ssim_sigma,
    )
