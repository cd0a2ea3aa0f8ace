"""Events: the container, file readers and writers, representations and warps."""

from evstereo.events.container import STRUCTURED_DTYPE, Events
from evstereo.events.io import detect_format, read, write  # noqa: F401
from evstereo.events.representations import (
    CountImage,
    EventFrame,
    VoxelGrid,
    to_count_image,
    to_event_frame,
    to_voxel_grid,
    voxel_grid_from_arrays,
    voxel_windows,
)
from evstereo.events.splat import splat_count_image, splat_voxel_grid
from evstereo.events.voxel_torch import to_voxel_grid_torch, to_voxel_grid_torch_batched
from evstereo.events.warp import SubpixelEvents, warp_by_disparity, warp_by_disparity_subpixel

__all__ = [
    "STRUCTURED_DTYPE",
    "CountImage",
    "EventFrame",
    "Events",
    "SubpixelEvents",
    "VoxelGrid",
    "splat_count_image",
    "splat_voxel_grid",
    "to_count_image",
    "to_event_frame",
    "to_voxel_grid",
    "to_voxel_grid_torch",
    "to_voxel_grid_torch_batched",
    "voxel_grid_from_arrays",
    "voxel_windows",
    "warp_by_disparity",
    "warp_by_disparity_subpixel",
]
