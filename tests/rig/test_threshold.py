"""Contrast threshold from frames and events with a known threshold."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.errors import EmptyWindowError, ShapeError
from evstereo.events import Events
from evstereo.rig import Frames, estimate_contrast_threshold, fit_contrast_threshold
from evstereo.rig.threshold import count_events
from evstereo.rig.toy import ToyScene, simulate_events


def recording(c_on: float, c_off: float, seed: int = 0):
    scene = ToyScene(16, 20, seed=seed)
    events = simulate_events(
        scene, np.arange(0, 500_000, 250), threshold_on=c_on, threshold_off=c_off
    )
    t = np.arange(5_000, 495_000, 10_000)
    frames = Frames.from_timestamps(t, 0, np.stack([scene.intensity(x) for x in t]))
    return frames, events


@pytest.mark.parametrize("c", [0.15, 0.3])
def test_single_threshold_within_10_percent(c):
    """Tolerance 10%: the fit is biased low when pixels fire rarely (about -7% at C = 0.3)."""
    frames, events = recording(c, c)
    fit = estimate_contrast_threshold(frames, events)
    assert fit.threshold == pytest.approx(c, rel=0.10)
    assert fit.threshold_on is None
    assert fit.samples > 1000
    assert fit.residual < c  # the residue of an ideal pixel stays within the band


def test_separate_on_off_within_5_percent():
    frames, events = recording(0.25, 0.15, seed=1)
    fit = estimate_contrast_threshold(frames, events, separate=True)
    assert fit.threshold_on == pytest.approx(0.25, rel=0.05)
    assert fit.threshold_off == pytest.approx(0.15, rel=0.05)


def test_robust_to_a_hot_pixel():
    frames, events = recording(0.2, 0.2, seed=2)
    n = 3000
    hot = Events(
        x=np.full(n, 3),
        y=np.full(n, 4),
        t=np.linspace(5000, 490_000, n).astype(np.int64),
        p=np.ones(n),
        height=16,
        width=20,
    )
    merged = np.concatenate([events.to_structured(), hot.to_structured()])
    merged = merged[np.argsort(merged["t"], kind="stable")]
    noisy = Events.from_structured(merged, 16, 20)
    assert estimate_contrast_threshold(frames, noisy).threshold == pytest.approx(0.2, rel=0.08)


def test_counts_and_errors(events):
    on, off = count_events(events)
    assert on.shape == (events.height, events.width)
    assert on.sum() == (events.p > 0).sum() and off.sum() == (events.p < 0).sum()
    with pytest.raises(ShapeError, match="share a shape"):
        fit_contrast_threshold(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(EmptyWindowError, match="no pixel has events"):
        fit_contrast_threshold(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
    frames = Frames.from_timestamps([0, 10], 0, [np.zeros((3, 3))] * 2)
    with pytest.raises(ShapeError, match="event sensor grid"):
        estimate_contrast_threshold(frames, events)
