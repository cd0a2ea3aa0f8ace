"""Applications of the stereo result: events aligned to the intensity camera, event-based
deblurring (EDI) and frame interpolation (``docs/applications.md``)."""

from evstereo.apps.align import (
    align_events,
    align_events_from_left_disparity,
    consistent_right_disparity,
    fatten_foreground,
    gather_events_to_left,
    gather_events_to_left_fattened,
    gather_events_to_left_subpixel,
    left_to_right_disparity,
    load_disparity,
    visible_in_right,
)
from evstereo.apps.edi import deblur, event_sums, events_span, exposure_mean_exp, frame_times
from evstereo.apps.interpolate import fit_contrast, interpolate
from evstereo.apps.refine import refine_right_disparity

__all__ = [
    "align_events",
    "align_events_from_left_disparity",
    "consistent_right_disparity",
    "deblur",
    "event_sums",
    "events_span",
    "exposure_mean_exp",
    "fatten_foreground",
    "fit_contrast",
    "frame_times",
    "gather_events_to_left",
    "gather_events_to_left_fattened",
    "gather_events_to_left_subpixel",
    "interpolate",
    "left_to_right_disparity",
    "load_disparity",
    "refine_right_disparity",
    "visible_in_right",
]
