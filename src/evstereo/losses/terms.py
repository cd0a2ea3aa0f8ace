"""The registry of self-supervised loss terms and what a term is given.

A term is a function of a :class:`TermInputs`: the two views, the net's ``(D^l, D^r)`` on them,
the loss config, and the net itself (:class:`StereoPasses`), so a term that needs more net
passes (``L_cc`` on the modality-swapped pair, ``L_itn`` on the same-view pairs) runs them
itself. :class:`~evstereo.losses.SelfSupervisedLoss` runs every registered term in
registration order and owns the weighted sum.

A new term is one file (its pure function, and the term function calling it) plus one
:func:`register_term` call in ``evstereo/losses/__init__.py``; its weight is
``losses.weights.<name>`` in a run's config (:class:`~evstereo.losses.LossConfig`), else the
``default_weight`` it registered with.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import torch

from evstereo.registry import Registry


class StereoPasses(Protocol):
    """The stereo net as a loss calls it: ``net("both", left, right, left_kind, right_kind)``
    gives ``(D^l, D^r)``, ``net("pyramid", left, right)`` the outputs coarse to fine, each
    ``(N, 1, H, W)`` pixels (:class:`evstereo.train.stereo_steps.StereoCaller` is one)."""

    def __call__(
        self,
        what: str,
        left: torch.Tensor,
        right: torch.Tensor,
        left_modality: str | None = None,
        right_modality: str | None = None,
    ) -> tuple[torch.Tensor, ...]: ...


@dataclass(frozen=True)
class TermInputs:
    """What every term is given.

    Attributes:
        net: the net, for the passes a term needs beyond ``(D^l, D^r)``.
        left: ``(N, C_l, H, W)`` I^l; right: ``(N, C_r, H, W)`` the right modality.
        disparity_left, disparity_right: ``(N, 1, H, W)`` ``D^l, D^r = net("both", left,
            right)``, pixels.
        config: the :class:`~evstereo.losses.LossConfig`.
        left_kind, right_kind: the modality kinds of ``left`` and ``right``.
        loss_right: ``(N, C, H, W)`` an image of the right view that the image-comparing
            terms (L_gd, L_sm) use instead of ``right`` (a reconstruction of the voxel grid
            the net reads: ``data.loss_recon``), or None.
    """

    net: StereoPasses
    left: torch.Tensor
    right: torch.Tensor
    disparity_left: torch.Tensor
    disparity_right: torch.Tensor
    config: Any
    left_kind: str
    right_kind: str
    loss_right: torch.Tensor | None = None

    @property
    def right_image(self) -> torch.Tensor:
        """The right view the image-comparing terms see: ``loss_right``, else ``right``."""
        return self.right if self.loss_right is None else self.loss_right


@dataclass(frozen=True)
class LossTerm:
    """One registered term.

    Attributes:
        name: its key in the loss's output (``gd``); its weight is ``config.weight_<name>``
            for the paper's four terms, else ``config.weights[name]``.
        compute: ``compute(inputs) -> ()`` scalar tensor.
        ramped: its weight follows the ramp of :func:`~evstereo.losses.loss_weights_at`.
        passes: net passes it runs itself.
        always: computed (and reported) even when its weight is 0.
        default_weight: its weight when the config names none (terms without a
            ``weight_<name>`` field).
    """

    name: str
    compute: Callable[[TermInputs], torch.Tensor]
    ramped: bool = False
    passes: int = 0
    always: bool = False
    default_weight: float = 0.0


LOSS_TERMS: Registry[LossTerm] = Registry("loss term")
"""Term name -> :class:`LossTerm`, in registration order (the order of the weighted sum)."""


def register_term(
    name: str,
    compute: Callable[[TermInputs], torch.Tensor],
    *,
    ramped: bool = False,
    passes: int = 0,
    always: bool = False,
    default_weight: float = 0.0,
) -> LossTerm:
    """Add a term (see :class:`LossTerm`).

    Raises:
        ConfigError: the name is taken.
    """
    term = LossTerm(name, compute, ramped, passes, always, float(default_weight))
    return LOSS_TERMS.register(name, term)


def registered_terms() -> list[LossTerm]:
    """The terms in registration order."""
    return [LOSS_TERMS.get(name) for name in LOSS_TERMS.ordered()]
