"""Geometry: disparity warps of images and the left-right check (pure torch functions)."""

from evstereo.geometry.warp import (
    left_right_consistency,
    sample_at_offset,
    warp_left_to_right,
    warp_right_to_left,
)

__all__ = ["left_right_consistency", "sample_at_offset", "warp_left_to_right", "warp_right_to_left"]
