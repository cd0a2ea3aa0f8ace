"""Real two-sensor rigs: calibration, rectification, exposures, clock offset, contrast threshold.

- :mod:`~evstereo.rig.calibration`: :class:`CameraModel`, :class:`Rig`, :class:`StereoPair`.
- :mod:`~evstereo.rig.readers`: :func:`read_rig` (DSEC, Kalibr, OpenCV files).
- :mod:`~evstereo.rig.rectify`: :func:`rectify_pair`, image backward maps, event forward maps.
- :mod:`~evstereo.rig.frames`: :class:`Frames` and the events of each frame.
- :mod:`~evstereo.rig.sync`: the offset between the two cameras' clocks.
- :mod:`~evstereo.rig.threshold`: the event camera's contrast threshold.
"""

from evstereo.rig.calibration import CameraModel, Rig, StereoPair
from evstereo.rig.event_maps import (
    ForwardMap,
    RectifiedEvents,
    event_forward_map,
    read_dsec_rectify_map,
    rectify_events,
)
from evstereo.rig.frames import (
    Frames,
    LazyImages,
    events_before,
    events_between,
    events_during_exposure,
    load_image,
    read_frames,
    read_timestamps,
)
from evstereo.rig.readers import read_dsec, read_kalibr, read_opencv, read_rig
from evstereo.rig.rectify import (
    StereoRectification,
    image_backward_map,
    rectify_image,
    rectify_pair,
    rectify_points,
)
from evstereo.rig.sync import (
    ClockOffset,
    estimate_offset,
    offset_from_activity,
    offset_from_triggers,
)
from evstereo.rig.threshold import (
    ContrastThreshold,
    estimate_contrast_threshold,
    fit_contrast_threshold,
)

__all__ = [
    "CameraModel",
    "ClockOffset",
    "ContrastThreshold",
    "ForwardMap",
    "Frames",
    "LazyImages",
    "RectifiedEvents",
    "Rig",
    "StereoPair",
    "StereoRectification",
    "estimate_contrast_threshold",
    "estimate_offset",
    "event_forward_map",
    "events_before",
    "events_between",
    "events_during_exposure",
    "fit_contrast_threshold",
    "image_backward_map",
    "load_image",
    "offset_from_activity",
    "offset_from_triggers",
    "read_dsec",
    "read_dsec_rectify_map",
    "read_frames",
    "read_kalibr",
    "read_opencv",
    "read_rig",
    "read_timestamps",
    "rectify_events",
    "rectify_image",
    "rectify_pair",
    "rectify_points",
]
