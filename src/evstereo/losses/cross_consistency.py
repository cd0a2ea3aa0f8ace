"""Cross-consistency L_cc: the modality-swapped pair must give back the same disparities.

Warping each modality into the other view by the predicted disparities synthesises a second
stereo pair of the same scene in which the modalities have traded places: the event modality
now sits in the left view, the intensity image in the right view. The scene and so its
disparities are unchanged, so the stereo net run on that pair must predict ``D^l`` and ``D^r``
again. Mirroring both synthetic views horizontally (and thereby swapping their roles) puts the
intensity image back into the net's first (left-camera, intensity-branch) slot, so a net with
one feature branch per modality can run on the pair unchanged.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import torch
from torch import nn

from evstereo.geometry import warp_left_to_right, warp_right_to_left
from evstereo.losses._checks import (
    check_disparity,
    check_image,
    check_mask,
    check_same_grid,
    masked_mean,
)
from evstereo.losses.occlusion import occlusion_mask

if TYPE_CHECKING:
    from evstereo.losses.terms import TermInputs


@dataclasses.dataclass(frozen=True)
class CrossPairs:
    """The modality-swapped pair to run the net on, and where its answer can be trusted.

    Attributes:
        left_input: ``(N, C, H, W)`` what to pass as the net's first (left-camera) input. With
            ``mirrored``: ``flip_x(W_{l->r}[I^l; D^r])``, the intensity image seen from the
            right view, mirrored. Without: ``W_{r->l}[I^r; D^l]``, the event modality seen
            from the left view.
        right_input: ``(N, C', H, W)`` the net's second input. With ``mirrored``:
            ``flip_x(W_{r->l}[I^r; D^l])``; without: ``W_{l->r}[I^l; D^r]``.
        mask_left: ``(N, 1, H, W)`` bool on the original left grid: warp valid and visible.
        mask_right: ``(N, 1, H, W)`` bool on the original right grid: warp valid and visible.
        mirrored: whether the inputs are mirrored (see :func:`cross_consistency`).
    """

    left_input: torch.Tensor
    right_input: torch.Tensor
    mask_left: torch.Tensor
    mask_right: torch.Tensor
    mirrored: bool


def make_cross_pairs(
    left: torch.Tensor,
    right: torch.Tensor,
    disparity_left: torch.Tensor,
    disparity_right: torch.Tensor,
    *,
    threshold_px: float = 2.0,
    mirror: bool = True,
    use_occlusion_mask: bool = True,
) -> CrossPairs:
    """Build the modality-swapped pair from the net's first predictions (detached).

    ``I^r -> left view: W_{r->l}[I^r; D^l](x) = I^r(x - D^l(x))`` and
    ``I^l -> right view: W_{l->r}[I^l; D^r](x) = I^l(x + D^r(x))``; no gradient flows through
    the disparities used here. ``mirror=True`` (default) flips both along x so the intensity
    image comes first (in a mirrored rig the right camera is the left one); ``mirror=False``
    keeps the views in place, with the event modality first, for nets whose inputs are
    modality-agnostic.

    Args:
        left: ``(N, C, H, W)`` intensity image I^l.
        right: ``(N, C', H, W)`` right event modality I^r.
        disparity_left, disparity_right: ``(N, 1, H, W)`` D^l and D^r in pixels.
        threshold_px: left-right check threshold for the masks.
        mirror: mirror the synthetic views (see above).
        use_occlusion_mask: also drop occluded pixels from the masks.

    Returns:
        A :class:`CrossPairs`. Call ``net(pairs.left_input, pairs.right_input)`` and give the
        two disparities to :func:`cross_consistency`.

    Examples:
        >>> img, d = torch.rand(1, 1, 4, 6), torch.ones(1, 1, 4, 6)
        >>> pairs = make_cross_pairs(img, img, d, d)
        >>> pairs.left_input.shape, pairs.mask_left[0, 0, 0].tolist()
        (torch.Size([1, 1, 4, 6]), [False, True, True, True, True, True])
    """
    check_image(left, "left")
    check_image(right, "right")
    check_disparity(disparity_left, "disparity_left")
    check_disparity(disparity_right, "disparity_right")
    for name, t in (("right", right), ("disparity_left", disparity_left)):
        check_same_grid(left, t, "left", name)
    check_same_grid(left, disparity_right, "left", "disparity_right")
    d_left, d_right = disparity_left.detach(), disparity_right.detach()
    other_on_left, mask_left = warp_right_to_left(right, d_left)
    intensity_on_right, mask_right = warp_left_to_right(left, d_right)
    if use_occlusion_mask:
        visible_left, visible_right = occlusion_mask(d_left, d_right, threshold_px)
        mask_left, mask_right = mask_left & visible_left, mask_right & visible_right
    if mirror:
        first, second = intensity_on_right.flip(-1), other_on_left.flip(-1)
    else:
        first, second = other_on_left, intensity_on_right
    return CrossPairs(first, second, mask_left, mask_right, mirror)


def cross_consistency(
    disparity_left: torch.Tensor,
    disparity_right: torch.Tensor,
    cross_disparity_first: torch.Tensor,
    cross_disparity_second: torch.Tensor,
    *,
    mask_left: torch.Tensor | None = None,
    mask_right: torch.Tensor | None = None,
    mirrored: bool = True,
    detach_original: bool = False,
) -> torch.Tensor:
    """Cross-consistency L_cc between the original and the modality-swapped predictions.

    With ``(D'_1, D'_2) = net(pairs.left_input, pairs.right_input)``, the swapped pair's
    disparities brought back to the original grids are

        mirrored:     D~^l = flip_x(D'_2),  D~^r = flip_x(D'_1)
        not mirrored: D~^l = D'_1,          D~^r = D'_2

    (in the mirrored rig the first input is the right view, so its disparity, mirrored back,
    is ``D^r``), and

        L_cc = ( sum M^l |D^l - D~^l| / sum M^l  +  sum M^r |D^r - D~^r| / sum M^r ) / 2

    in pixels, over the pixels of the whole batch kept by the masks (all pixels without).

    Args:
        disparity_left, disparity_right: ``(N, 1, H, W)`` D^l, D^r from ``net(I^l, I^r)``.
        cross_disparity_first, cross_disparity_second: ``(N, 1, H, W)`` the net's two outputs
            on the :class:`CrossPairs`.
        mask_left, mask_right: ``(N, 1, H, W)`` bool masks (``CrossPairs.mask_left/right``).
        mirrored: whether the pair was mirrored (``CrossPairs.mirrored``).
        detach_original: stop the gradient through D^l, D^r (they then act as targets only).

    Returns:
        Scalar tensor in pixels, >= 0; 0 when the swapped pair gives back the originals.

    Examples:
        >>> d_l, d_r = torch.full((1, 1, 2, 3), 2.0), torch.full((1, 1, 2, 3), 3.0)
        >>> cross_consistency(d_l, d_r, d_r, d_l).item()
        0.0
    """
    tensors = {
        "disparity_left": disparity_left,
        "disparity_right": disparity_right,
        "cross_disparity_first": cross_disparity_first,
        "cross_disparity_second": cross_disparity_second,
    }
    for name, t in tensors.items():
        check_disparity(t, name)
        check_same_grid(disparity_left, t, "disparity_left", name)
    check_mask(mask_left, disparity_left, "mask_left")
    check_mask(mask_right, disparity_left, "mask_right")
    if mirrored:
        back_left, back_right = cross_disparity_second.flip(-1), cross_disparity_first.flip(-1)
    else:
        back_left, back_right = cross_disparity_first, cross_disparity_second
    if detach_original:
        disparity_left, disparity_right = disparity_left.detach(), disparity_right.detach()
    error_left = masked_mean((disparity_left - back_left).abs(), mask_left)
    error_right = masked_mean((disparity_right - back_right).abs(), mask_right)
    return 0.5 * (error_left + error_right)


class CrossConsistencyLoss(nn.Module):
    """Module form of :func:`cross_consistency` taking the :class:`CrossPairs` for the masks.

    Examples:
        >>> img, d = torch.rand(1, 1, 4, 6), torch.ones(1, 1, 4, 6)
        >>> pairs = make_cross_pairs(img, img, d, d)
        >>> CrossConsistencyLoss()(d, d, d, d, pairs).item()
        0.0
    """

    def __init__(self, *, detach_original: bool = False) -> None:
        super().__init__()
        self.detach_original = detach_original

    def forward(
        self,
        disparity_left: torch.Tensor,
        disparity_right: torch.Tensor,
        cross_disparity_first: torch.Tensor,
        cross_disparity_second: torch.Tensor,
        pairs: CrossPairs,
    ) -> torch.Tensor:
        return cross_consistency(
            disparity_left,
            disparity_right,
            cross_disparity_first,
            cross_disparity_second,
            mask_left=pairs.mask_left,
            mask_right=pairs.mask_right,
            mirrored=pairs.mirrored,
            detach_original=self.detach_original,
        )


def cross_consistency_term(inputs: TermInputs) -> torch.Tensor:
    """L_cc of the self-supervised objective: two net passes on :func:`make_cross_pairs`
    (the intensity image first when mirrored, the event modality first otherwise) and
    :func:`cross_consistency` of their outputs with ``D^l, D^r``."""
    cfg = inputs.config
    pairs = make_cross_pairs(
        inputs.left,
        inputs.right,
        inputs.disparity_left,
        inputs.disparity_right,
        threshold_px=cfg.threshold_px,
        mirror=cfg.mirror_cross_pairs,
        use_occlusion_mask=cfg.use_occlusion_mask,
    )
    kinds = (inputs.left_kind, inputs.right_kind)
    first_kind, second_kind = kinds if pairs.mirrored else kinds[::-1]
    first, second = inputs.net("both", pairs.left_input, pairs.right_input, first_kind, second_kind)
    return cross_consistency(
        inputs.disparity_left,
        inputs.disparity_right,
        first,
        second,
        mask_left=pairs.mask_left,
        mask_right=pairs.mask_right,
        mirrored=pairs.mirrored,
    )
