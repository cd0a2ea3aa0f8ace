"""Guided matching: hints raise the finest volume's scores near them, and nowhere else."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import ConfigError, ShapeError
from evstereo.stereo import build
from evstereo.stereo.guidance import Guidance, guide_scores, hints_at

NAN = float("nan")


def test_hints_at_averages_the_known_pixels_and_needs_a_majority() -> None:
    hints = torch.tensor([[[[2.0, 4.0, NAN, NAN], [6.0, NAN, NAN, 9.0]]]])
    mean, has = hints_at(hints, (1, 2))
    assert mean.shape == has.shape == (1, 1, 1, 2)
    assert mean[0, 0, 0, 0].item() == pytest.approx(4.0)
    assert has.tolist() == [[[[True, False]]]]  # 3 of 4 known, then 1 of 4


@settings(max_examples=25, deadline=None)
@given(
    candidate=st.integers(0, 11),
    offset=st.floats(0.0, 0.4),
    strength=st.floats(0.5, 8.0),
    seed=st.integers(0, 2**16),
)
def test_a_strong_hint_moves_the_best_candidate_and_leaves_other_pixels(
    candidate: int, offset: float, strength: float, seed: int
) -> None:
    hint = candidate + (offset if candidate < 11 else -offset)  # within the 12 candidates
    g = torch.Generator().manual_seed(seed)
    volume = torch.randn(1, 12, 2, 3, generator=g)
    hints = torch.full((1, 1, 8, 12), NAN)
    hints[..., :4, :4] = hint * 4  # the top-left coarse pixel, at scale 4
    guided = guide_scores(volume, Guidance(hints, strength=100.0 * strength, width=1.0), 4)
    assert guided.shape == volume.shape
    assert int(guided[0, :, 0, 0].argmax()) == candidate
    unhinted = torch.ones(2, 3, dtype=torch.bool)
    unhinted[0, 0] = False
    assert torch.equal(guided[0, :, unhinted], volume[0, :, unhinted])
    assert torch.all(guided >= volume)  # the Gaussian only adds


def test_zero_strength_and_bad_guidance() -> None:
    volume = torch.randn(1, 5, 2, 2)
    hints = torch.full((1, 1, 8, 8), 4.0)
    assert torch.equal(guide_scores(volume, Guidance(hints, strength=0.0), 4), volume)
    with pytest.raises(ConfigError, match="strength must be >= 0 and width > 0"):
        Guidance(hints, strength=-1.0)
    with pytest.raises(ConfigError, match="width > 0"):
        Guidance(hints, width=0.0)
    with pytest.raises(ShapeError, match=r"hints must be \(N, 1, H, W\)"):
        Guidance(hints[0])
    with pytest.raises(ShapeError, match="hints are for 2 pairs, the volume for 1"):
        guide_scores(volume, Guidance(hints.repeat(2, 1, 1, 1)), 4)


def test_nets_take_guidance_at_any_input_size(tiny) -> None:
    torch.manual_seed(0)
    net = build(tiny("aanet")).eval()
    left, right = torch.rand(1, 1, 37, 53), torch.rand(1, 1, 37, 53)
    with torch.no_grad():
        plain = net(left, right).disparity
        empty = net(left, right, guidance=Guidance(torch.full((1, 1, 37, 53), NAN))).disparity
        hinted = net(left, right, guidance=Guidance(torch.full((1, 1, 37, 53), 9.0), 50.0))
        d_left, d_right = net.predict_both(
            left, right, guidance=(Guidance(torch.full((1, 1, 37, 53), 9.0), 50.0),) * 2
        )
    assert torch.equal(plain, empty)  # no hint, no change (the padding carries none)
    assert hinted.disparity.shape == (1, 1, 37, 53)
    assert torch.equal(d_left, hinted.disparity)
    assert d_right.shape == (1, 1, 37, 53)
    # the finest scale's soft-argmin (pyramid[2] of 16, 8, 4, ...) lands on the hint
    assert abs(float(hinted.pyramid[2].mean()) - 9.0) < abs(float(plain.mean()) - 9.0)
    with pytest.raises(ShapeError, match=r"hints are \(36, 53\) but the inputs 37x53"):
        net(left, right, guidance=Guidance(torch.zeros(1, 1, 36, 53)))
    pruner = build(tiny("deeppruner")).eval()
    with pytest.raises(ConfigError, match="guided matching needs a correlation volume"):
        pruner(left, right, guidance=Guidance(torch.zeros(1, 1, 37, 53)))


def test_mirrored_and_padded_hints() -> None:
    hints = torch.tensor([[[[1.0, 2.0, 3.0]]]])
    g = Guidance(hints, strength=1.5, width=2.0)
    assert g.mirrored().hints.tolist() == [[[[3.0, 2.0, 1.0]]]]
    padded = g.padded(2, 1).hints
    assert padded.shape == (1, 1, 2, 5)
    assert np.isnan(padded[0, 0, 1].numpy()).all() and np.isnan(padded[0, 0, 0, 3:].numpy()).all()
    assert (g.mirrored().strength, g.padded(1, 0).width) == (1.5, 2.0)
    assert g.padded(0, 0) is g
