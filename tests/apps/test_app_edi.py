"""EDI deblurring: exact cases, integration, the contrast search, errors."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.apps import edi
from evstereo.errors import EventsError, ShapeError
from evstereo.events import Events


def one_pixel_case(c: float = 0.25):
    """One pixel: intensity 0.2, then x e^c at 30 ms, x e^2c at 50 ms, back to x e^c at 80 ms."""
    events = Events(x=[0, 0, 0], y=[0, 0, 0], t=[30_000, 50_000, 80_000], p=[1, 1, -1],
                    height=1, width=1)  # fmt: skip
    base = 0.2
    # blurred over [0, 100 ms): 30 ms at base, 20 ms at base e^c, 30 ms at base e^2c, 20 ms e^c
    blurred = base * (0.3 + 0.2 * np.exp(c) + 0.3 * np.exp(2 * c) + 0.2 * np.exp(c))
    return events, np.array([[blurred]]), base


def test_single_pixel_exact_recovery():
    c = 0.25
    events, blurred, base = one_pixel_case(c)
    # frames at 15, 45, 75 ms (thirds' centres... of 0..90 ms? no: of the exposure 0..100 ms)
    frames, c_used = edi.deblur(blurred, events, 0, 100_000, c=c, num_frames=4, gamma=1.0,
                                span_us=(0, 100_000))  # fmt: skip
    assert c_used == c
    times = edi.frame_times(0, 100_000, 4)
    assert times.tolist() == [12_500, 37_500, 62_500, 87_500]
    expected = base * np.exp(c * np.array([0, 1, 2, 1]))
    np.testing.assert_allclose(frames[:, 0, 0], expected, rtol=1e-6)


def test_discrete_integration_converges_to_exact():
    c = 0.25
    events, blurred, base = one_pixel_case(c)
    exact = edi.exposure_mean_exp(events, 0, 100_000, c)
    errors = []
    for steps in (4, 16, 64, 256):
        approx = edi.exposure_mean_exp(events, 0, 100_000, c, integration="discrete",
                                       num_steps=steps)  # fmt: skip
        errors.append(abs(float(approx[0, 0] - exact[0, 0])))
    # reference f = 50 ms: E is 0 on [50, 80), +1.. so the exact mean is known
    expected = 0.3 * np.exp(-2 * c) + 0.2 * np.exp(-c) + 0.3 + 0.2 * np.exp(-c)
    assert exact[0, 0] == pytest.approx(expected, rel=1e-12)
    assert errors[-1] < 1e-9 or errors[-1] < errors[0] / 10


def test_exact_and_discrete_agree_on_random_events(rng):
    H, W = 6, 7
    n = 400
    t = np.sort(rng.integers(0, 20_000, n))
    ev = Events(x=rng.integers(0, W, n), y=rng.integers(0, H, n), t=t,
                p=rng.choice(np.array([-1, 1]), n), height=H, width=W)  # fmt: skip
    exact = edi.exposure_mean_exp(ev, 0, 20_000, 0.2, t_ref_us=7_000)
    fine = edi.exposure_mean_exp(ev, 0, 20_000, 0.2, t_ref_us=7_000, integration="discrete",
                                 num_steps=20_000)  # fmt: skip
    np.testing.assert_allclose(exact, fine, rtol=2e-3)


def test_ideal_moving_texture_exact_with_true_c(ideal_case):
    case = ideal_case
    frames, _ = edi.deblur(edi.encode(case.blurred, 1.0), case.events, case.t_start, case.t_end,
                           c=case.c, num_frames=3, gamma=1.0,
                           span_us=(case.t_start, case.t_end))  # fmt: skip
    for frame, t in zip(frames, edi.frame_times(case.t_start, case.t_end, 3), strict=True):
        np.testing.assert_allclose(frame, case.at(int(t)), atol=1e-5)
    blur_error = np.abs(case.blurred - case.at((case.t_start + case.t_end) // 2)).max()
    assert blur_error > 0.02  # the case is really blurred


def test_gamma_and_colour(ideal_case):
    """Gamma-encoded RGB in, the same gamma out: each channel is the gray result times its
    colour, exactly."""
    case = ideal_case
    colour = np.array([0.9, 0.6, 0.3])
    blurred_rgb = edi.encode(case.blurred[..., None] * colour, 2.2)
    frames, _ = edi.deblur(blurred_rgb, case.events, case.t_start, case.t_end, c=case.c,
                           gamma=2.2, span_us=(case.t_start, case.t_end))  # fmt: skip
    sharp = case.at((case.t_start + case.t_end) // 2)[..., None] * colour
    assert frames.shape == (1, *blurred_rgb.shape)
    np.testing.assert_allclose(frames[0], edi.encode(sharp, 2.2), atol=2e-3)


def test_contrast_search(ideal_case):
    """The search returns the minimiser of the energy; on the ideal case it does not
    over-correct, lands within 50 % of the true c, and the result is sharper than the input.
    (The energy is a heuristic: its minimum is not exactly at the true c, docs/applications.md.)"""
    case = ideal_case
    span = (case.t_start, case.t_end)
    exposure = edi.prepare_exposure(case.events, case.t_start, case.t_end)
    edge = edi.event_edge_image(case.events, exposure.t_ref_us, 12_500)
    energy = edi.SharpnessEnergy("tv+edge", edge, edi.total_variation(case.blurred))

    def cost(c: float) -> float:
        return energy(case.blurred / exposure.mean_exp(c))

    frames, c = edi.deblur(edi.encode(case.blurred, 1.0), case.events, case.t_start,
                           case.t_end, gamma=1.0, span_us=span)  # fmt: skip
    assert cost(c) <= min(cost(v) for v in np.geomspace(0.05, 0.8, 60)) + 1e-9
    assert 0.5 * case.c < c < 1.1 * case.c
    sharp = case.at(exposure.t_ref_us)
    assert np.abs(frames[0] - sharp).mean() < 0.7 * np.abs(case.blurred - sharp).mean()


def test_tv_alone_prefers_blur(ideal_case):
    """Documented behaviour: TV alone stops at c_min on thin features."""
    case = ideal_case
    _, c = edi.deblur(edi.encode(case.blurred, 1.0), case.events, case.t_start, case.t_end,
                      gamma=1.0, energy="tv", span_us=(case.t_start, case.t_end))  # fmt: skip
    assert c < 0.06


def test_golden_section():
    assert edi.golden_section(lambda x: (x - 0.37) ** 2, 0.0, 1.0) == pytest.approx(0.37, abs=1e-5)


def test_event_sums_signs():
    ev = Events(x=[0, 1, 0], y=[0, 0, 0], t=[10, 20, 30], p=[1, -1, -1], height=1, width=2)
    sums = edi.event_sums(ev, 20, np.array([40, 0, 20, 25]))
    assert sums.shape == (4, 1, 2)
    assert sums[:, 0, 0].tolist() == [-1.0, -1.0, 0.0, 0.0]
    assert sums[:, 0, 1].tolist() == [0.0, 1.0, 0.0, 0.0]


def test_error_window_not_covered(ideal_case):
    case = ideal_case
    with pytest.raises(EventsError, match="must cover the exposure"):
        edi.deblur(case.blurred, case.events, 50_000, 150_000, c=0.2, span_us=(0, 100_000))
    early = case.events.window(0, 40_000)
    with pytest.raises(EventsError, match="must cover the exposure"):
        edi.deblur(case.blurred, early, 0, 100_000, c=0.2)


def test_error_image_size(ideal_case):
    case = ideal_case
    with pytest.raises(ShapeError, match="16x64 sensor"):
        edi.deblur(np.zeros((10, 64)), case.events, 0, 100_000, span_us=(0, 100_000))
    with pytest.raises(ShapeError, match=r"\(H, W\) or \(H, W, 3\)"):
        edi.deblur(np.zeros((16, 64, 2)), case.events, 0, 100_000, span_us=(0, 100_000))


def test_error_bad_arguments(ideal_case):
    case = ideal_case
    span = (0, 100_000)
    with pytest.raises(EventsError, match="end after it starts"):
        edi.deblur(case.blurred, case.events, 100_000, 100_000, span_us=span)
    with pytest.raises(ValueError, match="energy must be one of"):
        edi.deblur(case.blurred, case.events, 0, 100_000, energy="sharp", span_us=span)
    with pytest.raises(ValueError, match="c_range"):
        edi.deblur(case.blurred, case.events, 0, 100_000, c_range=(0.5, 0.1), span_us=span)
    with pytest.raises(EventsError, match="no events"):
        edi.deblur(case.blurred, Events.empty(16, 64), 0, 100_000)


def test_coverage_is_half_open(ideal_case):
    """Events read over [t_s, t_e) (the last one before t_e) cover the exposure [t_s, t_e)."""
    from evstereo.apps.edi import check_coverage, events_span
    from evstereo.errors import EventsError

    window = ideal_case.events.window(20_000, 80_000)
    lo, hi = events_span(window)
    assert hi == int(window.t[-1]) + 1 and lo == int(window.t[0])
    check_coverage((20_000, 80_000), 20_000, 80_000)
    with pytest.raises(EventsError, match=r"span only \[20000, 80000\) us"):
        check_coverage((20_000, 80_000), 20_000, 80_001)
    with pytest.raises(EventsError, match="time span is unknown"):
        events_span(window.window(0, 0))
    frames, _ = edi.deblur(
        ideal_case.blurred, window, 20_000, 80_000, c=0.2, span_us=(20_000, 80_000)
    )
    assert frames.shape == (1, 16, 64)


def test_max_log_correction_bounds_the_change(ideal_case):
    from evstereo.apps.edi import encode, linearize

    blurred = encode(ideal_case.blurred * 4, 2.2)
    args = (blurred, ideal_case.events, 0, ideal_case.t_end)
    free, _ = edi.deblur(*args, c=0.2, span_us=(0, ideal_case.t_end))
    bounded, _ = edi.deblur(*args, c=0.2, span_us=(0, ideal_case.t_end), max_log_correction=0.1)
    ratio = np.log(linearize(bounded[0]) + 1e-9) - np.log(linearize(blurred) + 1e-9)
    assert np.abs(ratio).max() <= 0.1 + 1e-3
    assert np.abs(np.log(linearize(free[0]) + 1e-9) - np.log(linearize(blurred) + 1e-9)).max() > 0.2
    with pytest.raises(ValueError, match="max_log_correction must be > 0"):
        edi.deblur(*args, c=0.2, span_us=(0, ideal_case.t_end), max_log_correction=0.0)
