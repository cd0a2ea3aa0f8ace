"""Clock offset from triggers and from activity correlation, on data with a known offset."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.errors import EventsError
from evstereo.rig import Frames, estimate_offset, offset_from_activity, offset_from_triggers
from evstereo.rig.toy import ToyScene, simulate_events

PERIOD_US = 10_000


def test_triggers_with_missing_pulses_and_jitter(rng):
    t_true = np.cumsum(rng.uniform(9_800, 10_200, 120)).astype(np.int64)
    offset = 1_234_567  # the frame camera's clock is ahead
    frame_t = t_true + offset + rng.integers(-30, 31, t_true.size)
    triggers = np.delete(t_true, [0, 17, 64])  # three pulses lost, the first among them
    est = offset_from_triggers(triggers, frame_t)
    assert est.method == "triggers"
    assert abs(est.offset_us - offset) < 30
    assert est.matched == triggers.size
    assert est.confidence == pytest.approx(1.0)
    assert est.residual_us < 30
    assert est.ambiguity < 0.5  # the shift by one period spreads by the period's jitter


def test_perfectly_periodic_triggers_without_the_first_pulse_are_ambiguous():
    frames = np.arange(0, 200_000, 10_000)
    est = offset_from_triggers(frames[1:] - 777, frames)
    assert est.ambiguity == pytest.approx(1.0)


def test_triggers_bounded_search_and_errors():
    frames = np.arange(0, 100_000, 10_000)
    est = offset_from_triggers(frames - 2500, frames, max_abs_offset_us=5000)
    assert est.offset_us == pytest.approx(2500)
    with pytest.raises(EventsError, match="at least 2"):
        offset_from_triggers([5], frames)
    with pytest.raises(EventsError, match="sorted"):
        offset_from_triggers([5, 1, 9], frames)
    with pytest.raises(EventsError, match="within"):
        offset_from_triggers(frames + 500_000, frames, max_abs_offset_us=1000)


@pytest.fixture(scope="module")
def toy_recording():
    scene = ToyScene(16, 20, seed=3)
    events = simulate_events(scene, np.arange(0, 800_000, 250), threshold_on=0.2, threshold_off=0.2)
    frame_t = np.arange(5_000, 795_000, PERIOD_US)
    images = np.stack([scene.intensity(t) for t in frame_t]).astype(np.float32)
    return events, frame_t, images


@pytest.mark.parametrize("offset", [-37_500, 4_321, 250_000])
def test_activity_correlation_recovers_a_known_offset(toy_recording, offset):
    """Tolerance: a quarter of the frame period (2.5 ms at 100 Hz)."""
    events, frame_t, images = toy_recording
    frames = Frames.from_timestamps(frame_t + offset, 0, images)
    est = offset_from_activity(events, frames)
    assert est.method == "activity"
    assert abs(est.offset_us - offset) < PERIOD_US / 4
    assert est.confidence > 0.8
    assert est.ambiguity < 0.9
    assert estimate_offset(events, frames).offset_us == pytest.approx(est.offset_us)


def test_activity_on_a_steady_scene_has_low_confidence(toy_recording):
    events, frame_t, images = toy_recording
    still = Frames.from_timestamps(frame_t, 0, np.repeat(images[:1], len(frame_t), 0))
    est = offset_from_activity(events, still)
    assert est.confidence < 0.5
    with pytest.raises(EventsError, match="at least 3 frames"):
        offset_from_activity(events, Frames.from_timestamps([1, 2], 0, images[:2]))
