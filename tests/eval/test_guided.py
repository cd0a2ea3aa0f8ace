"""``<model>+guided``: a shipped model guided by sgbm-voxel's confident matches."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from evstereo.errors import ConfigError
from evstereo.eval.guided import GuidedMatcher, split_guided
from evstereo.eval.matcher import build_matcher
from evstereo.pipeline import StereoPipeline, shipped_stereo_path

from .test_edge_sgbm import textured_pair

needs_default = pytest.mark.skipif(
    not shipped_stereo_path("default").is_file(), reason="no default model ships"
)


def test_split_guided() -> None:
    assert split_guided("default+guided") == "default"
    assert split_guided("runs/a+b+guided") == "runs/a+b"
    assert split_guided("+guided") is None
    assert split_guided("default") is None
    assert split_guided("default+guide") is None


@needs_default
def test_guided_default_follows_the_matches_it_is_given() -> None:
    torch.set_num_threads(1)
    left, events, t_end = textured_pair(disparity=6, height=48, width=96)
    plain = StereoPipeline.load("default")
    guided = build_matcher("default+guided")
    assert isinstance(guided, GuidedMatcher)
    assert guided.name == "default+guided" and "guided by sgbm-voxel" in guided.describe()
    assert guided.max_disp_px == plain.max_disp_px and guided.card == plain.card
    hint_left, hint_right = guided.hints(left, events, t_end_us=t_end, window_ms=30.0)
    assert hint_left.shape == hint_right.shape == left.shape
    assert np.isnan(hint_left).any() and np.isfinite(hint_left).mean() > 0.2
    d_left, d_right = guided.predict(left, events, t_end_us=t_end, window_ms=30.0)
    p_left, _ = plain.predict(left, events, t_end_us=t_end, window_ms=30.0)
    assert d_left.shape == d_right.shape == left.shape and d_left.dtype == np.float32
    assert np.isfinite(d_left).all() and np.isfinite(d_right).all()
    inner = (slice(8, -8), slice(24, -8))
    assert not np.allclose(d_left, p_left)
    # on this texture (d = 6 everywhere) the hints are about 1 px off and the plain model
    # 1.2 px: guided, the model comes closer (0.88 px when this test was written)
    guided_error = float(np.abs(d_left[inner] - 6.0).mean())
    assert guided_error < 0.9 * float(np.abs(p_left[inner] - 6.0).mean())
    assert guided_error < 1.0
    one_pass = guided.disparity(left, events, t_end_us=t_end, window_ms=30.0)
    np.testing.assert_allclose(one_pass, d_left, atol=1e-5)
    weak = GuidedMatcher(plain, strength=0.0)
    np.testing.assert_allclose(weak.disparity(left, events, t_end_us=t_end, window_ms=30.0),
                               p_left, atol=1e-5)  # fmt: skip


def test_guidance_needs_an_event_model() -> None:
    with pytest.raises(ConfigError, match="intensity-intensity model; guidance by sgbm-voxel"):
        build_matcher("pretrain-gray+guided")
    with pytest.raises(ConfigError, match="width > 0"):
        GuidedMatcher(StereoPipeline.load("default"), width=-1.0)
    with pytest.raises(ConfigError, match="block_size must be odd"):
        GuidedMatcher(StereoPipeline.load("default"), hint_block_px=8)
    small = GuidedMatcher(StereoPipeline.load("default"), hint_block_px=5, hint_uniqueness=10)
    assert (small.hint_matcher.sgbm.block_size, small.hint_matcher.sgbm.uniqueness_ratio) == (5, 10)
    assert "block 5, uniqueness 10" in small.describe()


@needs_default
def test_hints_that_must_agree_over_windows_are_a_subset() -> None:
    left, events, t_end = textured_pair(disparity=6, height=48, width=96)
    pipe = StereoPipeline.load("default")
    one = GuidedMatcher(pipe)
    three = GuidedMatcher(pipe, agreement_windows=3, agreement_px=1.0)
    assert "agreeing over 3 windows within 1 px" in three.describe()
    single, _ = one.hints(left, events, t_end_us=t_end, window_ms=20.0, both=False)
    agreed, agreed_right = three.hints(left, events, t_end_us=t_end, window_ms=20.0)
    assert agreed.shape == agreed_right.shape == left.shape
    assert 0 < np.isfinite(agreed).sum() < np.isfinite(single).sum()
    windows, _ = pipe.windows_of(events, t_end_us=t_end, window_ms=20.0, history=2)
    each = [three.hint_matcher.match_voxel(left, w, both=False)[0] for w in windows.numpy()]
    kept = np.isfinite(agreed)
    assert all(np.isfinite(e[kept]).all() for e in each)
    spread = np.max(each, axis=0)[kept] - np.min(each, axis=0)[kept]
    assert spread.max() <= 1.0
    with pytest.raises(ConfigError, match="hints agree over 3 windows, but only 1 were given"):
        three.hints_of_windows(left, windows.numpy()[-1:])
    with pytest.raises(ConfigError, match="agreement_windows must be a whole number >= 1"):
        GuidedMatcher(pipe, agreement_windows=0)
    with pytest.raises(ConfigError, match="agreement_px must be > 0"):
        GuidedMatcher(pipe, agreement_px=0.0)
