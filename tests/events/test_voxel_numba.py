"""The compiled voxel accumulation: exact integer bins at every offset, and the same float32
grid as a numpy reference built from ``np.bincount`` (the former implementation's method)."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.events import Events, to_voxel_grid
from evstereo.events.voxel_numba import accumulate_voxel, finish_voxel


def bincount_reference(ev: Events, num_bins: int, t0: int, t1: int) -> np.ndarray:
    """``(B, H, W)`` float64: each bin's slice found in integers, weights by ``np.bincount``."""
    num_pixels = ev.height * ev.width
    grid = np.zeros((num_bins, num_pixels))
    pix = ev.y.astype(np.intp) * ev.width + ev.x
    p = ev.p.astype(np.float64)
    gaps, span = num_bins - 1, t1 - t0
    offset = ev.t - t0
    k = np.minimum(offset * gaps // span, gaps - 1)
    delta = offset * (gaps / span) - k
    for b in range(gaps):
        sel = k == b
        grid[b] += np.bincount(pix[sel], p[sel] * (1 - delta[sel]), num_pixels)
        grid[b + 1] += np.bincount(pix[sel], p[sel] * delta[sel], num_pixels)
    return grid.reshape(num_bins, ev.height, ev.width)


@pytest.mark.parametrize("span_us", [1, 3, 7, 1000, 49_999])
@pytest.mark.parametrize("num_bins", [2, 3, 5, 9])
def test_every_offset_lands_in_its_integer_bin(span_us, num_bins):
    gaps = num_bins - 1
    offsets = np.arange(span_us + 1, dtype=np.int64)
    if len(offsets) > 5000:
        offsets = np.unique(np.concatenate([offsets[:2000], offsets[-2000:], offsets[::97]]))
    for offset in offsets:
        grid = np.zeros((num_bins, 1))
        one = np.zeros(1, np.uint16)
        accumulate_voxel(one, one, np.ones(1, np.int8), np.array([7 + offset]), 7, span_us, 1, grid)
        k = min(int(offset) * gaps // span_us, gaps - 1)
        delta = int(offset) * gaps / span_us - k
        expected = np.zeros(num_bins)
        expected[k], expected[k + 1] = 1 - delta, delta
        np.testing.assert_allclose(grid[:, 0], expected, atol=1e-12, err_msg=f"offset {offset}")


@pytest.mark.parametrize("normalize", [False, True])
@pytest.mark.parametrize("num_bins", [1, 2, 5, 15])
def test_grid_equals_the_bincount_reference(num_bins, normalize):
    rng = np.random.default_rng(num_bins)
    n, H, W = 20_000, 13, 17
    ev = Events(
        x=rng.integers(0, W, n, dtype=np.uint16),
        y=rng.integers(0, H, n, dtype=np.uint16),
        t=np.sort(rng.integers(10**12, 10**12 + 50_000, n)),
        p=rng.choice(np.array([-1, 1], np.int8), n),
        height=H,
        width=W,
    )
    t0, t1 = int(ev.t[0]), int(ev.t[-1])
    if num_bins == 1:
        reference = np.zeros((1, H, W))
        np.add.at(reference[0], (ev.y, ev.x), ev.p.astype(np.float64))
    else:
        reference = bincount_reference(ev, num_bins, t0, t1)
    reference[np.abs(reference) <= 1e-9] = 0.0
    if normalize:
        keep = reference != 0
        values = reference[keep]
        reference[keep] = (values - values.mean()) / values.std()
    grid = to_voxel_grid(ev, num_bins, normalize=normalize)
    assert grid.dtype == np.float32 and grid.shape == (num_bins, H, W)
    np.testing.assert_allclose(grid, reference.astype(np.float32), rtol=2e-7, atol=2e-7)
    np.testing.assert_array_equal(grid == 0, reference == 0)


def test_finish_zeroes_residues_and_leaves_its_input():
    grid = np.array([[1e-12, 2.0, -2.0, 0.0, 4.0]])
    before = grid.copy()
    out = finish_voxel(grid, 1e-9, True)
    np.testing.assert_array_equal(grid, before)
    values = np.array([2.0, -2.0, 4.0])
    expected = np.zeros(5, np.float32)
    expected[[1, 2, 4]] = (values - values.mean()) / values.std()
    np.testing.assert_allclose(out[0], expected, rtol=1e-6)
    assert out.dtype == np.float32 and out[0, 0] == 0.0 and out[0, 3] == 0.0
    same = finish_voxel(np.array([3.0, 0.0, 3.0]), 1e-9, True)
    np.testing.assert_array_equal(same, [0.0, 0.0, 0.0])  # one value: only shifted by the mean
