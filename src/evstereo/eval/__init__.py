"""evstereo.eval."""

from evstereo.eval.metrics import MetricsAccumulator, accumulate, stereo_metrics

__all__ = ["MetricsAccumulator", "accumulate", "stereo_metrics"]
