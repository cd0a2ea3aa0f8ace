"""Event pictures and voxel-grid pictures."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.errors import ShapeError
from evstereo.events import Events, to_voxel_grid
from evstereo.viz import render_events, signed_to_rgb, voxel_to_image

WHITE, RED, BLUE = [255, 255, 255], [255, 0, 0], [0, 0, 255]


def small() -> Events:
    # (0,0): ON; (0,1): OFF; (1,2): ON + OFF cancel; (1,0): 2 ON + 1 OFF -> net ON
    return Events(
        x=[0, 1, 2, 2, 0, 0, 0],
        y=[0, 0, 1, 1, 1, 1, 1],
        t=[0, 1, 2, 3, 4, 5, 6],
        p=[1, -1, 1, -1, 1, 1, -1],
        height=2,
        width=3,
    )


def test_render_on_white():
    image = render_events(small())
    assert image.shape == (2, 3, 3) and image.dtype == np.uint8
    assert image.tolist() == [[RED, BLUE, WHITE], [RED, WHITE, WHITE]]


def test_render_over_gray_background():
    gray = np.full((2, 3), 0.5, dtype=np.float32)
    image = render_events(small(), background=gray)
    assert image[0, 0].tolist() == RED and image[0, 1].tolist() == BLUE
    assert image[0, 2].tolist() == [128, 128, 128] and image[1, 2].tolist() == [128, 128, 128]
    rgb = np.zeros((2, 3, 3), np.uint8)
    assert render_events(small(), background=rgb)[1, 1].tolist() == [0, 0, 0]
    assert gray.dtype == np.float32 and np.all(gray == 0.5)  # input untouched


def test_render_other_size_and_errors():
    cropped = render_events(small(), height=1, width=2)
    assert cropped.tolist() == [[RED, BLUE]]
    assert render_events(Events.empty(4, 5)).shape == (4, 5, 3)
    with pytest.raises(ShapeError, match=r"background must be \(2, 3\)"):
        render_events(small(), background=np.zeros((3, 2)))


def test_signed_to_rgb_values():
    rgb = signed_to_rgb(np.array([[2.0, 1.0, 0.0, -0.5, -3.0]]), scale=1.0)
    assert rgb.tolist() == [[RED, RED, WHITE, [128, 128, 255], BLUE]]


def test_voxel_to_image_bins_and_sum(events):
    voxel = to_voxel_grid(events, 5)
    bins = voxel_to_image(voxel, gap_px=2)
    assert bins.shape == (20, 5 * 30 + 4 * 2, 3) and bins.dtype == np.uint8
    assert np.all(bins[:, 30:32] == 128)  # the gap between bins 0 and 1
    scale = 1.0
    np.testing.assert_array_equal(
        voxel_to_image(voxel, scale=scale)[:, 31 * 2 : 31 * 2 + 30], signed_to_rgb(voxel[2], scale)
    )
    total = voxel_to_image(voxel, mode="sum", scale=scale)
    assert total.shape == (20, 30, 3)
    np.testing.assert_array_equal(total, signed_to_rgb(voxel.sum(axis=0), scale))
    empty = voxel_to_image(np.zeros((3, 2, 2)))
    assert np.all(empty[:, [0, 1, 3, 4, 6, 7]] == 255)


def test_voxel_to_image_errors():
    with pytest.raises(ShapeError, match=r"\(B, H, W\)"):
        voxel_to_image(np.zeros((4, 4)))
    with pytest.raises(ValueError, match="mode must be one of"):
        voxel_to_image(np.zeros((2, 4, 4)), mode="stack")
    with pytest.raises(ValueError, match="scale must be > 0"):
        voxel_to_image(np.zeros((2, 4, 4)), scale=0.0)
