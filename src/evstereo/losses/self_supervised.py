"""The combined self-supervised objective, its config and the loss-weight schedule.

    L = l_gd L_gd + l_sm L_sm + l_cc(step) L_cc + l_itn(step) L_itn

The paper's weights are the defaults (1, 0.1, 0.025, 0.005; rho 1; t 2). ``l_cc`` and
``l_itn`` can ramp in linearly after a warm-up on ``L_gd + L_sm`` alone (see
:func:`loss_weights_at`).
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import torch
from torch import nn

from evstereo.errors import ConfigError
from evstereo.losses.gradient_consistency import GD_SCALES
from evstereo.losses.terms import LOSS_TERMS, StereoPasses, TermInputs, registered_terms


@dataclasses.dataclass(frozen=True)
class LossConfig:
    """Hyper-parameters of the self-supervised objective (YAML-loadable, strict).

    Attributes:
        weight_gd, weight_sm, weight_cc, weight_itn: lambda of each term (paper: 1, 0.1,
            0.025, 0.005).
        rho: scale of the event modality's gradient in L_gd (1 synthetic, 1.5 real).
        threshold_px: left-right check threshold ``t`` of the occlusion masks.
        scales: L_gd downsampling factors; ``(1,)`` is the paper's single scale, ``(1, 2, 4)``
            widens its reach.
        gradient_form: ``"magnitude"`` (authors' code) or ``"direction"`` (dx, dy apart).
        smoothness_normalisation: ``"mean"`` (d / mean d) or ``"raw"`` disparity in L_sm.
        use_occlusion_mask: mask occluded pixels in L_gd, L_cc and L_itn.
        mirror_cross_pairs: mirror the modality-swapped pair so the intensity image comes first.
        ramp_start_step: step at which l_cc and l_itn start to ramp in from 0.
        ramp_steps: steps over which they reach their full value (0: switch on at once).
        ssim_window, ssim_sigma: SSIM Gaussian window size and width (px).
        weights: lambda of each registered term that has no ``weight_<name>`` field (a term
            added with :func:`~evstereo.losses.register_term`), by term name; a term missing
            here takes its registered ``default_weight``.
    """

    weight_gd: float = 1.0
    weight_sm: float = 0.1
    weight_cc: float = 0.025
    weight_itn: float = 0.005
    rho: float = 1.0
    threshold_px: float = 2.0
    scales: tuple[int, ...] = GD_SCALES
    gradient_form: Literal["magnitude", "direction"] = "magnitude"
    smoothness_normalisation: Literal["mean", "raw"] = "mean"
    use_occlusion_mask: bool = True
    mirror_cross_pairs: bool = True
    ramp_start_step: int = 0
    ramp_steps: int = 0
    ssim_window: int = 11
    ssim_sigma: float = 1.5
    weights: dict[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("weight_gd", "weight_sm", "weight_cc", "weight_itn"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"loss {name} must be >= 0, got {getattr(self, name)}")
        for name, value in self.weights.items():
            if hasattr(self, f"weight_{name}"):
                raise ConfigError(
                    f"the weight of loss term '{name}' is the field weight_{name}, not weights"
                )
            if not (isinstance(value, (int, float)) and value >= 0):
                raise ConfigError(f"loss weights['{name}'] must be a number >= 0, got {value!r}")
        if not self.rho > 0:
            raise ConfigError(f"loss rho must be > 0, got {self.rho}")
        if not self.threshold_px > 0:
            raise ConfigError(f"loss threshold_px must be > 0, got {self.threshold_px}")
        if not self.scales or any(int(s) != s or s < 1 for s in self.scales):
            raise ConfigError(f"loss scales must be positive integers, got {self.scales}")
        if self.gradient_form not in ("magnitude", "direction"):
            raise ConfigError(
                f"loss gradient_form must be 'magnitude' or 'direction', got {self.gradient_form!r}"
            )
        if self.smoothness_normalisation not in ("mean", "raw"):
            raise ConfigError(
                "loss smoothness_normalisation must be 'mean' or 'raw', got "
                f"{self.smoothness_normalisation!r}"
            )
        if self.ramp_start_step < 0 or self.ramp_steps < 0:
            raise ConfigError(
                f"loss ramp_start_step and ramp_steps must be >= 0, got {self.ramp_start_step} "
                f"and {self.ramp_steps}"
            )
        if self.ssim_window < 1 or self.ssim_window % 2 == 0:
            raise ConfigError(f"loss ssim_window must be odd and positive, got {self.ssim_window}")
        if not self.ssim_sigma > 0:
            raise ConfigError(f"loss ssim_sigma must be > 0, got {self.ssim_sigma}")


@dataclasses.dataclass(frozen=True)
class LossWeights:
    """The four lambdas in force at one step."""

    gd: float
    sm: float
    cc: float
    itn: float


def loss_weights_at(step: int, config: LossConfig) -> LossWeights:
    """The loss weights at training ``step`` (0-based).

    ``l_gd`` and ``l_sm`` are constant; ``l_cc`` and ``l_itn`` are multiplied by

        r(step) = clip((step - ramp_start_step) / ramp_steps, 0, 1)

    (with ``ramp_steps = 0``: 0 before ``ramp_start_step``, 1 from it on). The defaults
    (0, 0) give the paper's constant weights.

    Examples:
        >>> cfg = LossConfig(ramp_start_step=100, ramp_steps=200)
        >>> [loss_weights_at(s, cfg).cc for s in (0, 100, 200, 300, 1000)]
        [0.0, 0.0, 0.0125, 0.025, 0.025]
    """
    ramp = _ramp(step, config)
    return LossWeights(
        gd=config.weight_gd,
        sm=config.weight_sm,
        cc=config.weight_cc * ramp,
        itn=config.weight_itn * ramp,
    )


class SelfSupervisedLoss(nn.Module):
    """L = l_gd L_gd + l_sm L_sm + l_cc L_cc + l_itn L_itn; stores a :class:`LossConfig`.

    The loss is given the net (:class:`~evstereo.losses.terms.StereoPasses`) and runs every
    pass it needs: ``(D^l, D^r) = net("both", I^l, I^r)``, then each registered term
    (:data:`~evstereo.losses.terms.LOSS_TERMS`, in registration order) on them: ``L_gd``
    (:func:`gradient_consistency_multiscale` at ``config.scales`` over both views), ``L_sm``
    (the mean over both views of :func:`edge_aware_smoothness`), ``L_cc`` (two passes on
    :func:`make_cross_pairs`, :func:`cross_consistency`) and ``L_itn`` (two passes on
    :func:`make_internal_pairs`, :func:`internal_loss`). A term with extra passes is left out
    (reported as 0) while its weight at ``step`` is 0.

    ``forward`` returns a dict of scalar tensors: one per term (``gd``, ``sm``, ``cc``,
    ``itn``: unweighted) and ``total`` (the weighted sum, the one to back-propagate).

    Examples:
        >>> def net(what, left, right, *kinds):
        ...     d = torch.ones(1, 1, 16, 16)
        ...     return (d, d) if what == "both" else (d,)
        >>> loss = SelfSupervisedLoss(LossConfig(weight_cc=0.0, weight_itn=0.0))
        >>> img = torch.rand(1, 1, 16, 16)
        >>> sorted(loss(net, img, img))
        ['cc', 'gd', 'itn', 'sm', 'total']
        >>> loss.passes(0)
        2
    """

    def __init__(self, config: LossConfig | None = None) -> None:
        super().__init__()
        self.config = config if config is not None else LossConfig()

    def weights_at(self, step: int) -> LossWeights:
        return loss_weights_at(step, self.config)

    def term_weights(self, step: int) -> dict[str, float]:
        """Each registered term's weight at ``step``: ``config.weight_<name>`` (the paper's
        four terms) or ``config.weights[name]`` (else the term's ``default_weight``), times
        the ramp of :func:`loss_weights_at` for a ramped term.

        Raises:
            ConfigError: ``config.weights`` names a term that is not registered.
        """
        unknown = sorted(set(self.config.weights) - set(LOSS_TERMS))
        if unknown:
            raise ConfigError(
                f"loss weights name unknown terms {unknown}; known: {LOSS_TERMS.names()}"
            )
        ramp = _ramp(step, self.config)
        weights = {}
        for term in registered_terms():
            weight = getattr(self.config, f"weight_{term.name}", None)
            if weight is None:
                weight = float(self.config.weights.get(term.name, term.default_weight))
            weights[term.name] = weight * ramp if term.ramped else weight
        return weights

    def active(self, name: str, step: int) -> bool:
        """Whether the term ``name`` is computed at ``step``."""
        term = LOSS_TERMS.get(name)
        return term.always or self.term_weights(step)[name] > 0

    def needs_cross(self, step: int) -> bool:
        """Whether ``L_cc`` (and its two passes) runs at ``step``."""
        return self.active("cc", step)

    def needs_internal(self, step: int) -> bool:
        """Whether ``L_itn`` (and its two passes) runs at ``step``."""
        return self.active("itn", step)

    def passes(self, step: int) -> int:
        """Net passes one call makes at ``step``: 2 for ``(D^l, D^r)`` plus each active term's."""
        return 2 + sum(t.passes for t in registered_terms() if self.active(t.name, step))

    def forward(
        self,
        net: StereoPasses,
        left: torch.Tensor,
        right: torch.Tensor,
        *,
        step: int = 0,
        left_kind: str = "image",
        right_kind: str = "recon",
        loss_right: torch.Tensor | None = None,
        capture: dict[str, torch.Tensor] | None = None,
    ) -> dict[str, torch.Tensor]:
        """Run the net and evaluate the objective.

        Args:
            net: the stereo net as :class:`~evstereo.losses.terms.StereoPasses`.
            left: ``(N, C, H, W)`` I^l; right: ``(N, C', H, W)`` the right modality.
            step: training step (0-based), for the weight schedule.
            left_kind, right_kind: the modality kinds of ``left`` and ``right``.
            loss_right: ``(N, C, H, W)`` the right image L_gd and L_sm compare instead of
                ``right`` (:attr:`~evstereo.losses.terms.TermInputs.loss_right`), or None.
            capture: a dict that receives the pass's ``disparity_left`` and
                ``disparity_right`` (``(N, 1, H, W)``, in the graph), for a caller's own
                extra term; or None.

        Returns:
            ``{<term>..., "total"}`` scalar tensors.
        """
        disparity_left, disparity_right = net("both", left, right)
        if capture is not None:
            capture["disparity_left"], capture["disparity_right"] = disparity_left, disparity_right
        inputs = TermInputs(
            net=net,
            left=left,
            right=right,
            disparity_left=disparity_left,
            disparity_right=disparity_right,
            config=self.config,
            left_kind=left_kind,
            right_kind=right_kind,
            loss_right=loss_right,
        )
        return self.terms(inputs, step=step)

    def terms(self, inputs: TermInputs, *, step: int = 0) -> dict[str, torch.Tensor]:
        """The terms and their weighted sum for given ``(D^l, D^r)`` (in ``inputs``)."""
        weights = self.term_weights(step)
        zero = inputs.disparity_left.new_zeros(())
        out: dict[str, torch.Tensor] = {}
        total: torch.Tensor | None = None
        for term in registered_terms():
            weight = weights[term.name]
            value = term.compute(inputs) if term.always or weight > 0 else zero
            out[term.name] = value
            total = weight * value if total is None else total + weight * value
        out["total"] = total if total is not None else zero
        return out


def _ramp(step: int, config: LossConfig) -> float:
    """The ramp factor of :func:`loss_weights_at` at ``step``."""
    if step < 0:
        raise ConfigError(f"step must be >= 0, got {step}")
    start, length = config.ramp_start_step, config.ramp_steps
    if length == 0:
        return 1.0 if step >= start else 0.0
    return min(1.0, max(0.0, (step - start) / length))
