"""EDI with per-event weights (sub-pixel alignment) and with the sensor's lin-log response."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.apps import edi
from evstereo.apps.edi_response import LinLogResponse, latent_intensity
from evstereo.errors import ShapeError
from evstereo.events import Events

EVENTS = Events(x=[0, 0, 0], y=[0, 0, 0], t=[30_000, 50_000, 80_000], p=[1, 1, -1],
                height=1, width=1)  # fmt: skip
# E(t) from f = 50 ms on [0, 30), [30, 50), [50, 80), [80, 100) ms
LEVELS_FROM_F = np.array([-2, -1, 0, -1])
DURATIONS = np.array([0.3, 0.2, 0.3, 0.2])  # fractions of the 100 ms exposure


def lin_log_pixel(latent: float, c: float, response: LinLogResponse):
    """The blurred left value of one pixel whose sensor intensity at f is ``latent``, and its
    intensity (left units) on the four stretches of :data:`EVENTS`."""
    intensity = response.inverse(response.forward(latent) + c * LEVELS_FROM_F) / response.gain
    return float((DURATIONS * intensity).sum()), intensity


@pytest.mark.parametrize("latent", [0.03, 0.1, 0.5])  # linear segment, across the knee, log
def test_lin_log_recovers_the_latent_intensity_exactly(latent):
    response = LinLogResponse(gain=0.8)
    c = 0.25
    blurred, intensity = lin_log_pixel(latent, c, response)
    frames, _ = edi.deblur(np.array([[blurred]]), EVENTS, 0, 100_000, c=c, num_frames=4,
                           gamma=1.0, span_us=(0, 100_000), response=response)  # fmt: skip
    # frames at 12.5, 37.5, 62.5, 87.5 ms: one in each stretch
    np.testing.assert_allclose(frames[:, 0, 0], intensity, rtol=1e-6)
    exposure = edi.prepare_exposure(EVENTS, 0, 100_000)
    got = latent_intensity(exposure, np.array([[blurred]]), c, response)
    assert got[0, 0] == pytest.approx(latent / response.gain, rel=1e-9)


def test_pure_log_model_is_wrong_in_the_linear_segment():
    response = LinLogResponse()
    c = 0.25
    blurred, intensity = lin_log_pixel(0.03, c, response)
    log_frames, _ = edi.deblur(np.array([[blurred]]), EVENTS, 0, 100_000, c=c, num_frames=4,
                               gamma=1.0, span_us=(0, 100_000))  # fmt: skip
    # each event is a smaller log step there than c, so pure-log EDI misses by > 5 %
    assert np.abs(log_frames[:, 0, 0] / intensity - 1).max() > 0.05


def test_lin_log_matches_log_far_above_the_knee(rng):
    H, W, n = 5, 6, 300
    ev = Events(x=rng.integers(0, W, n), y=rng.integers(0, H, n),
                t=np.sort(rng.integers(0, 20_000, n)), p=rng.choice(np.array([-1, 1]), n),
                height=H, width=W)  # fmt: skip
    blurred = rng.uniform(0.6, 0.8, (H, W))
    response = LinLogResponse(knee=1.5 / 255)  # linear only below 1.5/255
    log, _ = edi.deblur(blurred, ev, 0, 20_000, c=0.05, gamma=1.0, span_us=(0, 20_000))
    lin_log, _ = edi.deblur(blurred, ev, 0, 20_000, c=0.05, gamma=1.0, span_us=(0, 20_000),
                            response=response)  # fmt: skip
    np.testing.assert_allclose(lin_log, log, rtol=1e-5)


def test_lin_log_refuses_discrete_integration_and_bad_parameters():
    with pytest.raises(ValueError, match="integration='exact'"):
        edi.deblur(np.array([[0.5]]), EVENTS, 0, 100_000, c=0.2, span_us=(0, 100_000),
                   integration="discrete", response=LinLogResponse())  # fmt: skip
    with pytest.raises(ValueError, match="knee"):
        LinLogResponse(knee=0.5 / 255)
    with pytest.raises(ValueError, match="gain"):
        LinLogResponse(gain=0.0)


def test_weights_scale_each_events_step():
    blurred = np.array([[0.3]])
    half = np.full(len(EVENTS), 0.5)
    weighted, _ = edi.deblur(blurred, EVENTS, 0, 100_000, c=0.4, num_frames=4, gamma=1.0,
                             span_us=(0, 100_000), weights=half)  # fmt: skip
    halved, _ = edi.deblur(blurred, EVENTS, 0, 100_000, c=0.2, num_frames=4, gamma=1.0,
                           span_us=(0, 100_000))  # fmt: skip
    np.testing.assert_allclose(weighted, halved, rtol=1e-6)
    ones, _ = edi.deblur(blurred, EVENTS, 0, 100_000, c=0.4, num_frames=4, gamma=1.0,
                         span_us=(0, 100_000), weights=np.ones(len(EVENTS)))  # fmt: skip
    plain, _ = edi.deblur(blurred, EVENTS, 0, 100_000, c=0.4, num_frames=4, gamma=1.0,
                          span_us=(0, 100_000))  # fmt: skip
    np.testing.assert_array_equal(ones, plain)


def test_weights_follow_the_exposure_window():
    # an event before the exposure carries weight 9: it must not leak into the exposure's
    ev = Events(x=[0, 0], y=[0, 0], t=[5, 60_000], p=[1, 1], height=1, width=1)
    exposure = edi.prepare_exposure(ev, 10_000, 100_000, weights=np.array([9.0, 0.5]))
    assert exposure.level.tolist() == [0.5]
    sums = edi.event_sums(ev, 0, np.array([70_000]), weights=np.array([9.0, 0.5]))
    assert sums[0, 0, 0] == pytest.approx(9.5)


def test_weights_of_the_wrong_length_are_refused():
    with pytest.raises(ShapeError, match="one per event"):
        edi.deblur(np.array([[0.3]]), EVENTS, 0, 100_000, c=0.2, span_us=(0, 100_000),
                   weights=np.ones(2))  # fmt: skip
