"""evstereo.eval."""

from evstereo.eval.metrics import MetricsAccumulator, accumulate, stereo_metrics
from evstereo.eval.sgbm import SgbmMatcher, fill_invalid_horizontal
from evstereo.eval.stereo_eval import evaluate_stereo

__all__ = [
    "MetricsAccumulator",
    "SgbmMatcher",
    "accumulate",
    "evaluate_stereo",
    "fill_invalid_horizontal",
    "stereo_metrics",
]
