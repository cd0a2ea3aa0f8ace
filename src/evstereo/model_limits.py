"""A model's limits, said in the open: its disparity range and the size it was trained at.

A stereo net predicts disparities in ``[0, max_disp_px]`` only; a scene nearer than that range
allows comes out clipped at its top, silently. :func:`saturation_warning` says so when a
prediction piles up there (more than :data:`SATURATION_FRACTION` of its pixels within
:data:`SATURATION_MARGIN_PX` of the top). The training size comes from the model card
(``data.crop``, the training crops, and the card's ``trained_size`` when it records one).

Examples:
    >>> limits = ModelLimits(max_disp_px=48, trained_size=(96, 128), trained_on="synthetic")
    >>> limits.describe()
    'disparity range 0-48 px, trained on 96x128 crops (synthetic)'
    >>> saturation_warning(np.full((4, 4), 47.5, np.float32), 48) is not None
    True
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

SATURATION_FRACTION = 0.02
SATURATION_MARGIN_PX = 1.0


@dataclass(frozen=True)
class ModelLimits:
    """What a model can and cannot see.

    Attributes:
        max_disp_px: the largest disparity it predicts, pixels.
        trained_size: ``(height, width)`` of its training crops, or None when unknown or not
            trained (a classical matcher).
        trained_on: the training data's folder as the card names it, or None.
    """

    max_disp_px: float
    trained_size: tuple[int, int] | None = None
    trained_on: str | None = None

    @classmethod
    def from_card(cls, card: Mapping[str, Any], max_disp_px: float) -> ModelLimits:
        """The limits a model card records (``trained_size`` or ``data.crop``, and
        ``data.train_dir``)."""
        data = card.get("data") if isinstance(card.get("data"), Mapping) else {}
        size = card.get("trained_size") or data.get("crop")
        return cls(
            max_disp_px=float(max_disp_px),
            trained_size=None if not size else (int(size[0]), int(size[1])),
            trained_on=None if data.get("train_dir") is None else str(data["train_dir"]),
        )

    def describe(self) -> str:
        """``disparity range 0-<max> px, trained on <H>x<W> crops (<data>)``."""
        text = f"disparity range 0-{self.max_disp_px:g} px"
        if self.trained_size is not None:
            text += f", trained on {self.trained_size[0]}x{self.trained_size[1]} crops"
        if self.trained_on is not None:
            text += f" ({self.trained_on})"
        return text


def saturated_fraction(
    disparity: np.ndarray, max_disp_px: float, margin_px: float = SATURATION_MARGIN_PX
) -> float:
    """The share of finite pixels of ``disparity`` (``(H, W)``, pixels) at or above
    ``max_disp_px - margin_px`` (0 without finite pixels)."""
    values = np.asarray(disparity, np.float64)
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return 0.0
    return float((finite >= float(max_disp_px) - margin_px).mean())


def saturation_warning(
    disparity: np.ndarray, max_disp_px: float, *, fraction: float = SATURATION_FRACTION
) -> str | None:
    """A warning when more than ``fraction`` of the prediction sits within
    :data:`SATURATION_MARGIN_PX` of ``max_disp_px`` (the scene is probably nearer than the
    model's range allows), else None."""
    share = saturated_fraction(disparity, max_disp_px)
    if share <= fraction:
        return None
    return (
        f"warning: {100 * share:.1f}% of the pixels are within {SATURATION_MARGIN_PX:g} px of "
        f"the model's largest disparity ({max_disp_px:g} px): the scene is probably nearer "
        "than its range allows and those values are clipped; downscale the pair (disparity "
        "shrinks with it) or use a model with a larger range"
    )


__all__ = ["ModelLimits", "saturated_fraction", "saturation_warning"]
