"""Self-supervised losses for intensity-event stereo, each a pure function of tensors.

L = l_gd L_gd + l_sm L_sm + l_cc L_cc + l_itn L_itn (Gu, Zhou, Chu et al. 2022); see
``docs/losses.md`` for the equations and the choices made where the paper is silent.
"""

from evstereo.losses.cross_consistency import (
    CrossConsistencyLoss,
    CrossPairs,
    cross_consistency,
    cross_consistency_term,
    make_cross_pairs,
)
from evstereo.losses.gradient_consistency import (
    GD_SCALES,
    GradientConsistencyLoss,
    downsample_pair,
    gradient_consistency,
    gradient_consistency_multiscale,
    gradient_consistency_term,
)
from evstereo.losses.gradients import gradient_magnitude, image_gradients
from evstereo.losses.internal import (
    InternalLoss,
    InternalPairs,
    internal_loss,
    internal_term,
    make_internal_pairs,
)
from evstereo.losses.occlusion import occlusion_mask
from evstereo.losses.self_supervised import (
    LossConfig,
    LossWeights,
    SelfSupervisedLoss,
    loss_weights_at,
)
from evstereo.losses.smoothness import SmoothnessLoss, edge_aware_smoothness, smoothness_term
from evstereo.losses.ssim import SSIM, gaussian_window, ssim
from evstereo.losses.supervised import SupervisedLoss, supervised_loss, valid_disparity_mask
from evstereo.losses.terms import LOSS_TERMS, LossTerm, TermInputs, register_term

# the terms of SelfSupervisedLoss, in the order of its weighted sum; a new term registers here
register_term("gd", gradient_consistency_term, always=True)
register_term("sm", smoothness_term, always=True)
register_term("cc", cross_consistency_term, ramped=True, passes=2)
register_term("itn", internal_term, ramped=True, passes=2)

__all__ = [
    "GD_SCALES",
    "LOSS_TERMS",
    "SSIM",
    "LossTerm",
    "TermInputs",
    "register_term",
    "CrossConsistencyLoss",
    "CrossPairs",
    "GradientConsistencyLoss",
    "InternalLoss",
    "InternalPairs",
    "LossConfig",
    "LossWeights",
    "SelfSupervisedLoss",
    "SmoothnessLoss",
    "SupervisedLoss",
    "cross_consistency",
    "downsample_pair",
    "edge_aware_smoothness",
    "gaussian_window",
    "gradient_consistency",
    "gradient_consistency_multiscale",
    "gradient_magnitude",
    "image_gradients",
    "internal_loss",
    "loss_weights_at",
    "make_cross_pairs",
    "make_internal_pairs",
    "occlusion_mask",
    "ssim",
    "supervised_loss",
    "valid_disparity_mask",
]
