"""evstereo.viz: event pictures, disparity colours, PNG files and contact sheets."""

from evstereo.viz.disparity import colorize_disparity
from evstereo.viz.events import render_events, signed_to_rgb, voxel_to_image
from evstereo.viz.images import (
    contact_sheet,
    read_disparity_png,
    read_png,
    save_png,
    to_uint8,
    write_disparity_png,
)

__all__ = [
    "colorize_disparity",
    "contact_sheet",
    "read_disparity_png",
    "read_png",
    "render_events",
    "save_png",
    "signed_to_rgb",
    "to_uint8",
    "voxel_to_image",
    "write_disparity_png",
]
