"""Internal loss L_itn: the two modalities of one view must give zero disparity."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch
from torch import nn

from evstereo.errors import ShapeError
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
class InternalPairs:
    """Same-view pairs: an intensity image and an event modality that share one viewpoint.

    Attributes:
        left_intensity: ``(N, C, H, W)`` I^l.
        left_other: ``(N, C', H, W)`` ``W_{r->l}[I^r; D^l]``, the event modality seen from the left.
        right_intensity: ``(N, C, H, W)`` ``W_{l->r}[I^l; D^r]``, the intensity seen from the right.
        right_other: ``(N, C', H, W)`` I^r.
        mask_left: ``(N, 1, H, W)`` bool, where ``left_other`` is a valid, visible sample.
        mask_right: ``(N, 1, H, W)`` bool, where ``right_intensity`` is.
    """

    left_intensity: torch.Tensor
    left_other: torch.Tensor
    right_intensity: torch.Tensor
    right_other: torch.Tensor
    mask_left: torch.Tensor
    mask_right: torch.Tensor


def make_internal_pairs(
    left: torch.Tensor,
    right: torch.Tensor,
    disparity_left: torch.Tensor,
    disparity_right: torch.Tensor,
    *,
    threshold_px: float = 2.0,
    use_occlusion_mask: bool = True,
) -> InternalPairs:
    """Build the two same-view pairs from the net's first predictions (detached).

    Left view: ``(I^l, I^r(x - D^l(x)))``; right view: ``(I^l(x + D^r(x)), I^r)``. Run
    ``net(pairs.left_intensity, pairs.left_other)`` and ``net(pairs.right_intensity,
    pairs.right_other)``: a pair of one viewpoint has zero disparity, so every output should
    be 0 (:func:`internal_loss`).

    Args:
        left: ``(N, C, H, W)`` I^l; right: ``(N, C', H, W)`` I^r.
        disparity_left, disparity_right: ``(N, 1, H, W)`` D^l and D^r in pixels.
        threshold_px: left-right check threshold for the masks.
        use_occlusion_mask: also drop occluded pixels from the masks.

    Returns:
        An :class:`InternalPairs`.

    Examples:
        >>> img, d = torch.rand(1, 1, 4, 6), torch.zeros(1, 1, 4, 6)
        >>> torch.allclose(make_internal_pairs(img, img, d, d).left_other, img)
        True
    """
    check_image(left, "left")
    check_image(right, "right")
    check_disparity(disparity_left, "disparity_left")
    check_disparity(disparity_right, "disparity_right")
    check_same_grid(left, right, "left", "right")
    check_same_grid(left, disparity_left, "left", "disparity_left")
    check_same_grid(left, disparity_right, "left", "disparity_right")
    d_left, d_right = disparity_left.detach(), disparity_right.detach()
    other_on_left, mask_left = warp_right_to_left(right, d_left)
    intensity_on_right, mask_right = warp_left_to_right(left, d_right)
    if use_occlusion_mask:
        visible_left, visible_right = occlusion_mask(d_left, d_right, threshold_px)
        mask_left, mask_right = mask_left & visible_left, mask_right & visible_right
    return InternalPairs(left, other_on_left, intensity_on_right, right, mask_left, mask_right)


def internal_loss(
    disparities: Sequence[torch.Tensor], masks: Sequence[torch.Tensor | None] | None = None
) -> torch.Tensor:
    """Internal loss L_itn = (1 / K) sum_k ( sum M_k |D_k| / sum M_k ), in pixels.

    ``D_k`` are the disparities the net predicts on same-view pairs (both outputs of each
    pair), whose truth is 0; ``M_k`` their masks (all pixels when ``None``). Each term is a
    mean over the kept pixels of the whole batch; the K terms are averaged.

    Args:
        disparities: K ``(N, 1, H, W)`` tensors.
        masks: K bool ``(N, 1, H, W)`` masks or ``None`` entries, or ``None`` for no masks.

    Returns:
        Scalar tensor in pixels, >= 0.

    Examples:
        >>> internal_loss([torch.tensor([[[[1.0, -3.0]]]]), torch.zeros(1, 1, 1, 2)]).item()
        1.0
    """
    disparities = list(disparities)
    if not disparities:
        raise ShapeError("internal_loss needs at least one disparity tensor, got none")
    masks = [None] * len(disparities) if masks is None else list(masks)
    if len(masks) != len(disparities):
        raise ShapeError(f"internal_loss got {len(disparities)} disparities but {len(masks)} masks")
    terms = []
    for k, (d, m) in enumerate(zip(disparities, masks, strict=True)):
        check_disparity(d, f"disparities[{k}]")
        check_mask(m, d, f"masks[{k}]")
        terms.append(masked_mean(d.abs(), m))
    return torch.stack(terms).mean()


class InternalLoss(nn.Module):
    """Module form of :func:`internal_loss` for the outputs on :class:`InternalPairs`.

    ``forward(left_outputs, right_outputs, pairs)``: the net's outputs on the left-view pair
    (masked by ``pairs.mask_left``) and on the right-view pair (``pairs.mask_right``).

    Examples:
        >>> img, d = torch.rand(1, 1, 4, 6), torch.zeros(1, 1, 4, 6)
        >>> pairs = make_internal_pairs(img, img, d, d)
        >>> InternalLoss()([d + 2.0], [d], pairs).item()
        1.0
    """

    def forward(
        self,
        left_outputs: Sequence[torch.Tensor],
        right_outputs: Sequence[torch.Tensor],
        pairs: InternalPairs | None = None,
    ) -> torch.Tensor:
        left_outputs, right_outputs = list(left_outputs), list(right_outputs)
        if pairs is None:
            masks = None
        else:
            masks = [pairs.mask_left] * len(left_outputs) + [pairs.mask_right] * len(right_outputs)
        return internal_loss(left_outputs + right_outputs, masks)


def internal_term(inputs: TermInputs) -> torch.Tensor:
    """L_itn of the self-supervised objective: one net pass on each same-view pair of
    :func:`make_internal_pairs` (its finest output) and :func:`internal_loss` of the two
    under their masks."""
    cfg = inputs.config
    pairs = make_internal_pairs(
        inputs.left,
        inputs.right,
        inputs.disparity_left,
        inputs.disparity_right,
        threshold_px=cfg.threshold_px,
        use_occlusion_mask=cfg.use_occlusion_mask,
    )
    on_left = inputs.net("pyramid", pairs.left_intensity, pairs.left_other)[-1]
    on_right = inputs.net("pyramid", pairs.right_intensity, pairs.right_other)[-1]
    return internal_loss([on_left, on_right], [pairs.mask_left, pairs.mask_right])
