"""Edge-aware disparity smoothness L_sm."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import torch
from torch import nn

from evstereo.errors import ConfigError
from evstereo.losses._checks import check_disparity, check_image, check_same_grid

if TYPE_CHECKING:
    from evstereo.losses.terms import TermInputs

Normalisation = Literal["mean", "raw"]
_NORMALISATIONS = ("mean", "raw")


def edge_aware_smoothness(
    disparity: torch.Tensor,
    image: torch.Tensor,
    *,
    normalisation: Normalisation = "mean",
    eps: float = 1e-7,
) -> torch.Tensor:
    """Edge-aware smoothness of one view.

        L_sm = mean_x |dx d*| exp(-|dx I|) + mean_y |dy d*| exp(-|dy I|)

    with forward differences ``dx f(x, y) = f(x + 1, y) - f(x, y)`` (the means run over the
    ``N * H * (W - 1)`` and ``N * (H - 1) * W`` positions where they exist), ``|dx I|`` the
    channel mean of the image's absolute differences, and ``d*`` the disparity:
    ``"mean"`` (default) ``d* = d / (mean_{H, W}(d) + eps)`` per sample, which makes the term
    blind to the overall disparity scale (a net cannot lower it by shrinking all
    disparities); ``"raw"`` ``d* = d`` in pixels. The mean is not detached.

    Args:
        disparity: ``(N, 1, H, W)`` disparity in pixels.
        image: ``(N, C, H, W)`` image of the same view (intensity or reconstruction).
        normalisation: ``"mean"`` or ``"raw"``.
        eps: guard of the mean normalisation.

    Returns:
        Scalar tensor, >= 0; 0 for a constant disparity.

    Examples:
        >>> d = torch.tensor([[[[0.0, 0.0, 1.0, 1.0]]]])
        >>> round(edge_aware_smoothness(d, torch.zeros(1, 1, 1, 4), normalisation="raw").item(), 4)
        0.3333
    """
    check_disparity(disparity, "disparity")
    check_image(image, "image")
    check_same_grid(disparity, image, "disparity", "image")
    if normalisation == "mean":
        d = disparity / (disparity.mean(dim=(2, 3), keepdim=True) + eps)
    elif normalisation == "raw":
        d = disparity
    else:
        raise ConfigError(
            f"unknown smoothness normalisation {normalisation!r}; known: {list(_NORMALISATIONS)}"
        )
    total = disparity.new_zeros(())
    if d.shape[-1] > 1:
        dx_d = (d[..., :, 1:] - d[..., :, :-1]).abs()
        dx_i = (image[..., :, 1:] - image[..., :, :-1]).abs().mean(dim=1, keepdim=True)
        total = total + (dx_d * torch.exp(-dx_i)).mean()
    if d.shape[-2] > 1:
        dy_d = (d[..., 1:, :] - d[..., :-1, :]).abs()
        dy_i = (image[..., 1:, :] - image[..., :-1, :]).abs().mean(dim=1, keepdim=True)
        total = total + (dy_d * torch.exp(-dy_i)).mean()
    return total


class SmoothnessLoss(nn.Module):
    """Module form of :func:`edge_aware_smoothness`; stores the normalisation.

    Examples:
        >>> SmoothnessLoss()(torch.ones(1, 1, 4, 4), torch.rand(1, 3, 4, 4)).item()
        0.0
    """

    def __init__(self, *, normalisation: Normalisation = "mean", eps: float = 1e-7) -> None:
        super().__init__()
        if normalisation not in _NORMALISATIONS:
            raise ConfigError(
                f"unknown smoothness normalisation {normalisation!r}; known: {list(_NORMALISATIONS)}"
            )
        self.normalisation, self.eps = normalisation, eps

    def forward(self, disparity: torch.Tensor, image: torch.Tensor) -> torch.Tensor:
        return edge_aware_smoothness(
            disparity, image, normalisation=self.normalisation, eps=self.eps
        )


def smoothness_term(inputs: TermInputs) -> torch.Tensor:
    """L_sm of the self-supervised objective: the mean over both views of
    :func:`edge_aware_smoothness` (``D^l`` against ``I^l``, ``D^r`` against ``I^r``, the
    right view as :attr:`TermInputs.right_image`)."""
    norm = inputs.config.smoothness_normalisation
    return 0.5 * (
        edge_aware_smoothness(inputs.disparity_left, inputs.left, normalisation=norm)
        + edge_aware_smoothness(inputs.disparity_right, inputs.right_image, normalisation=norm)
    )
