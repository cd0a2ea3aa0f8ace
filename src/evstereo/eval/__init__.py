"""evstereo.eval: metrics, matchers (learned nets with their front end, SGBM) and one
evaluation loop over any of them."""

from evstereo.eval.matcher import Matcher, build_matcher, known_matchers, register_matcher
from evstereo.eval.metrics import MetricsAccumulator, accumulate, stereo_metrics
from evstereo.eval.sgbm import SgbmMatcher, fill_invalid_horizontal
from evstereo.eval.sgbm_stereo import SgbmStereo
from evstereo.eval.stereo_eval import (
    FramePrediction,
    evaluate_stereo,
    predict_frames,
    score_frames,
)

__all__ = [
    "FramePrediction",
    "Matcher",
    "MetricsAccumulator",
    "SgbmMatcher",
    "SgbmStereo",
    "accumulate",
    "build_matcher",
    "evaluate_stereo",
    "fill_invalid_horizontal",
    "known_matchers",
    "predict_frames",
    "register_matcher",
    "score_frames",
    "stereo_metrics",
]
