"""Disparity colouring."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

from evstereo.errors import ShapeError
from evstereo.viz import colorize_disparity


def test_shape_dtype_and_nan_black():
    d = np.linspace(0, 40, 12, dtype=np.float32).reshape(3, 4)
    d[1, 2] = np.nan
    d[2, 0] = np.inf
    image = colorize_disparity(d, max_disp=40)
    assert image.shape == (3, 4, 3) and image.dtype == np.uint8
    assert image[1, 2].tolist() == [0, 0, 0] and image[2, 0].tolist() == [0, 0, 0]
    assert np.isnan(d[1, 2])  # input untouched


def test_end_colours_follow_the_colour_map():
    magma = matplotlib.colormaps["magma"]
    image = colorize_disparity(np.array([[0.0, 10.0, 25.0]]), max_disp=10.0)
    end = np.rint(np.array(magma(1.0)[:3]) * 255).astype(int).tolist()
    start = np.rint(np.array(magma(0.0)[:3]) * 255).astype(int).tolist()
    assert image[0, 0].tolist() == start
    assert image[0, 1].tolist() == end and image[0, 2].tolist() == end  # clipped


def test_default_max_is_largest_valid_value():
    gray = colorize_disparity(np.array([[0.0, 2.0, 4.0, np.nan]]), cmap="gray")
    assert gray[0, :, 0].tolist() == [0, 128, 255, 0]
    assert colorize_disparity(np.full((2, 2), np.nan)).max() == 0
    assert colorize_disparity(np.zeros((2, 2)), cmap="gray").max() == 0


def test_errors():
    with pytest.raises(ShapeError, match=r"\(H, W\)"):
        colorize_disparity(np.zeros((1, 2, 3)))
    with pytest.raises(ValueError, match="max_disp must be > 0"):
        colorize_disparity(np.zeros((2, 2)), max_disp=0)
    with pytest.raises(ValueError, match="unknown colour map 'nope'.*magma|unknown colour map"):
        colorize_disparity(np.zeros((2, 2)), cmap="nope")
