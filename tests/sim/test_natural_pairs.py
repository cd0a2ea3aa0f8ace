"""Tests of the natural stereo-pair generator: shapes, ranges, determinism, and that both
views and both ground-truth maps describe one scene."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.sim.natural_pairs import (
    NaturalPairConfig,
    NaturalPairs,
    draw_natural_pair,
    draw_right_events,
)
from evstereo.sim.textures import TexturePool, luminance, texture_square


@pytest.fixture(scope="module")
def pool() -> TexturePool:
    return TexturePool(0, per_kind=4, size=64)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    height=st.integers(8, 48),
    width=st.integers(16, 80),
    max_disp=st.floats(1.0, 15.0),
)
def test_pairs_have_their_shapes_and_range(seed, height, width, max_disp, pool) -> None:
    config = NaturalPairConfig(height=height, width=width, max_disp_px=max_disp)
    pair = draw_natural_pair(np.random.default_rng(seed), config, pool)
    assert pair.left.shape == (height, width, 3) and pair.right.shape == (height, width)
    for image in (pair.left, pair.right):
        assert image.dtype == np.float32 and 0.0 <= image.min() and image.max() <= 1.0
    for d in (pair.disparity_left, pair.disparity_right):
        assert d.shape == (height, width) and np.isfinite(d).all()
        assert d.min() >= 0.0 and d.max() <= max_disp + 1e-4


def test_the_same_seed_gives_the_same_pair(pool) -> None:
    config = NaturalPairConfig(height=24, width=32, max_disp_px=10)
    a = draw_natural_pair(np.random.default_rng(5), config, pool)
    b = draw_natural_pair(np.random.default_rng(5), config, pool)
    c = draw_natural_pair(np.random.default_rng(6), config, pool)
    assert np.array_equal(a.left, b.left) and np.array_equal(a.disparity_right, b.disparity_right)
    assert not np.array_equal(a.left, c.left)


def test_source_items_are_fixed_and_seed_tuples_differ() -> None:
    source = NaturalPairs(NaturalPairConfig(height=16, width=24, max_disp_px=8), length=3, seed=1)
    assert len(source) == 3
    assert np.array_equal(source.pair(2).left, source.pair(2).left)
    assert not np.array_equal(source.pair((2, (0, 0))).left, source.pair((2, (0, 1))).left)
    with pytest.raises(ValueError, match="length"):
        NaturalPairs(NaturalPairConfig(), length=0)


def _consistent_fraction(d_left: np.ndarray, d_right: np.ndarray) -> np.ndarray:
    """Left pixels whose match ``x - d`` lands in the right view and carries the same
    disparity (visible in both views)."""
    H, W = d_left.shape
    xs = np.arange(W)[None, :] - d_left
    inside = (xs >= 0) & (xs <= W - 1)
    xr = np.clip(np.rint(xs).astype(int), 0, W - 1)
    looked_up = np.take_along_axis(d_right, xr, axis=1)
    return inside & (np.abs(looked_up - d_left) < 0.5)


def test_both_views_show_one_scene(pool) -> None:
    """Where a left pixel is seen by both cameras, its right match carries the same
    disparity and, without the cameras' photometric draw, the same brightness."""
    config = NaturalPairConfig(height=64, width=96, max_disp_px=20, photometric=False)
    fractions, errors, shuffled = [], [], []
    for seed in range(6):
        pair = draw_natural_pair(np.random.default_rng(seed), config, pool)
        both = _consistent_fraction(pair.disparity_left, pair.disparity_right)
        fractions.append(both.mean())
        gray = luminance(pair.left)
        H, W = gray.shape
        xs = np.arange(W)[None, :] - pair.disparity_left
        rows = np.repeat(np.arange(H)[:, None], W, axis=1)
        x0 = np.clip(np.floor(xs).astype(int), 0, W - 2)
        a = xs - x0
        warped = (1 - a) * pair.right[rows, x0] + a * pair.right[rows, x0 + 1]
        errors.append(np.abs(warped - gray)[both].mean())
        shuffled.append(np.abs(np.roll(pair.right, 7, axis=1) - gray)[both].mean())
    assert np.mean(fractions) > 0.7
    # matching at the true disparity beats a wrong shift by a wide margin
    assert np.mean(errors) < 0.35 * np.mean(shuffled)


def test_config_errors() -> None:
    with pytest.raises(ValueError, match="at least 8x8"):
        NaturalPairConfig(height=4, width=32)
    with pytest.raises(ValueError, match="max_slope"):
        NaturalPairConfig(max_slope=0.6)
    with pytest.raises(ValueError, match="max_disp_px"):
        NaturalPairConfig(width=32, max_disp_px=40)


def test_right_events_end_at_the_pose(pool) -> None:
    pair = draw_natural_pair(
        np.random.default_rng(3), NaturalPairConfig(height=32, width=48, max_disp_px=12), pool
    )
    events, t_end = draw_right_events(pair.right, np.random.default_rng(0), duration_ms=100)
    assert (events.height, events.width) == (32, 48)
    assert len(events) > 100
    assert t_end == 100_001 and int(events.t[-1]) < t_end


def test_the_event_camera_sees_the_scene_without_frame_noise(pool) -> None:
    """``right_scene`` is the right frame before its pixel noise (which, moving with the image,
    would fire events everywhere): equal without the photometric draw, close with it."""
    plain = NaturalPairConfig(height=32, width=48, max_disp_px=12, photometric=False)
    pair = draw_natural_pair(np.random.default_rng(1), plain, pool)
    assert np.array_equal(pair.right, pair.right_scene)
    noisy = NaturalPairConfig(height=32, width=48, max_disp_px=12)
    diffs = []
    for seed in range(8):
        pair = draw_natural_pair(np.random.default_rng(seed), noisy, pool)
        assert pair.right_scene.shape == pair.right.shape
        diffs.append(np.abs(pair.right - pair.right_scene).mean())
    assert 0 < max(diffs) < 0.03


def test_pool_textures_are_fixed_by_the_seed_and_kinds_are_checked() -> None:
    a, b = TexturePool(3, per_kind=2, size=16), TexturePool(3, per_kind=2, size=16)
    assert all(
        np.array_equal(x, y)
        for kind in a.textures
        for x, y in zip(a.textures[kind], b.textures[kind], strict=True)
    )
    drawn = a.draw(np.random.default_rng(0), "photo")
    assert drawn.shape == (16, 16, 3) and 0.0 <= drawn.min() and drawn.max() <= 1.0
    with pytest.raises(ValueError, match="unknown texture kind"):
        texture_square(np.random.default_rng(0), "flat")
