"""Frame interpolation with events."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.apps import edi, interpolate
from evstereo.apps.interpolate import fit_contrast
from evstereo.errors import EventsError, ShapeError


def test_endpoints_return_the_frames(ideal_case, rng):
    case = ideal_case
    f0 = rng.uniform(0.1, 0.9, (16, 64, 3)).astype(np.float32)
    f1 = rng.uniform(0.1, 0.9, (16, 64, 3)).astype(np.float32)
    frames, c = interpolate(f0, f1, 0, 100_000, case.events, np.array([0, 100_000]), c=0.2,
                            span_us=(0, 100_000))  # fmt: skip
    assert c == 0.2 and frames.shape == (2, 16, 64, 3) and frames.dtype == np.float32
    np.testing.assert_allclose(frames[0], f0, atol=1e-5)
    np.testing.assert_allclose(frames[1], f1, atol=1e-5)


def test_ideal_case_in_between_is_exact(ideal_case):
    case = ideal_case
    f0, f1 = edi.encode(case.at(0), 1.0), edi.encode(case.at(100_000), 1.0)
    times = np.array([25_000, 50_000, 75_000])
    frames, _ = interpolate(f0, f1, 0, 100_000, case.events, times, c=case.c, gamma=1.0,
                            span_us=(0, 100_000))  # fmt: skip
    for frame, t in zip(frames, times, strict=True):
        np.testing.assert_allclose(frame, case.at(int(t)), atol=1e-5)


def test_fitted_contrast(ideal_case):
    case = ideal_case
    c = fit_contrast(case.at(0), case.at(100_000), case.events.window(1, 100_001))
    assert c == pytest.approx(case.c, rel=0.02)
    _, c2 = interpolate(edi.encode(case.at(0), 1.0), edi.encode(case.at(100_000), 1.0), 0,
                        100_000, case.events, np.array([50_000]), gamma=1.0,
                        span_us=(0, 100_000))  # fmt: skip
    assert c2 == pytest.approx(case.c, rel=0.02)


def test_errors(ideal_case):
    case = ideal_case
    f = np.zeros((16, 64))
    span = (0, 100_000)
    with pytest.raises(EventsError, match="t1 must come after t0"):
        interpolate(f, f, 100, 100, case.events, np.array([100]), c=0.2, span_us=span)
    with pytest.raises(EventsError, match=r"must lie in \[0, 1000\]"):
        interpolate(f, f, 0, 1000, case.events, np.array([2000]), c=0.2, span_us=span)
    with pytest.raises(ShapeError, match="differ in shape"):
        interpolate(f, np.zeros((16, 64, 3)), 0, 1000, case.events, np.array([5]), c=0.2,
                    span_us=span)  # fmt: skip
    with pytest.raises(ShapeError, match="16x64 sensor"):
        interpolate(np.zeros((8, 64)), f, 0, 1000, case.events, np.array([5]), c=0.2)
    with pytest.raises(EventsError, match="must cover"):
        interpolate(f, f, 0, 200_000, case.events, np.array([5]), c=0.2, span_us=span)


def test_interpolate_weights_scale_each_events_step():
    from evstereo.apps import interpolate
    from evstereo.events import Events

    ev = Events(x=[0, 0], y=[0, 0], t=[10, 30], p=[1, 1], height=1, width=1)
    f0, f1 = np.array([[0.2]]), np.array([[0.2 * np.exp(0.4)]])
    half, _ = interpolate(f0, f1, 0, 40, ev, [20], c=0.4, gamma=1.0, span_us=(0, 41),
                          weights=np.array([0.5, 0.5]))  # fmt: skip
    plain, _ = interpolate(f0, f1, 0, 40, ev, [20], c=0.2, gamma=1.0, span_us=(0, 41))
    np.testing.assert_allclose(half, plain, rtol=1e-6)
    with pytest.raises(ShapeError, match="one per event"):
        interpolate(f0, f1, 0, 40, ev, [20], c=0.2, span_us=(0, 41), weights=np.ones(3))
