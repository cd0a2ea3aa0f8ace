"""Rectified events keep their sub-pixel positions in the representations (no empty lines)."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.events import Events, to_count_image, to_voxel_grid
from evstereo.rig import read_rig, rectify_events, rectify_pair


def every_pixel_once(height: int, width: int) -> Events:
    ys, xs = np.mgrid[0:height, 0:width]
    n = xs.size
    return Events(
        x=xs.ravel(),
        y=ys.ravel(),
        t=np.arange(n, dtype=np.int64),
        p=np.where(np.arange(n) % 3 == 0, -1, 1),
        height=height,
        width=width,
    )


def test_dsec_magnifying_rectification_leaves_no_empty_pixels(shared_data):
    # cam1 (RGB, HxW 1080x1440) with cam3 (events 480x640): the rectified 480x640 view magnifies the
    # event sensor, so some rectified pixels are reached by no raw pixel when positions round.
    rig = read_rig(shared_data / "calibration" / "dsec_cam_to_cam.yaml")
    rect = rectify_pair(rig, size=(480, 640))
    events = every_pixel_once(480, 640)
    sub = rectify_events(events, rect, subpixel=True)
    rounded = to_count_image(rectify_events(events, rect).to_events()).sum(0)
    splat = sub.to_count_image()
    assert splat.shape == (2, 480, 640) and splat.dtype == np.float32
    assert (rounded == 0).mean() > 0.05  # the curved grid of empty lines
    assert (splat.sum(0) == 0).mean() == 0.0
    assert splat[0].sum() == pytest.approx(np.sum(sub.p > 0), rel=1e-6)
    assert splat[1].sum() == pytest.approx(np.sum(sub.p < 0), rel=1e-6)
    grid = sub.to_voxel_grid(5, normalize=False)
    assert grid.shape == (5, 480, 640) and (np.abs(grid).sum(0) == 0).mean() == 0.0
    assert grid.sum(dtype=np.float64) == pytest.approx(float(sub.p.sum()), abs=1e-2)


def test_rounded_rectified_events_give_the_events_grid_exactly(shared_data):
    rig = read_rig(shared_data / "calibration" / "dsec_cam_to_cam.yaml")
    rect = rectify_pair(rig, size=(120, 160))
    events = every_pixel_once(480, 640)
    whole = rectify_events(events, rect)
    assert whole.to_voxel_grid(3).tobytes() == to_voxel_grid(whole.to_events(), 3).tobytes()
    assert whole.to_count_image().tobytes() == to_count_image(whole.to_events()).tobytes()
