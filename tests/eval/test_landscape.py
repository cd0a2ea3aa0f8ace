"""Loss landscapes: minima at a known shift, the summary's definitions, modality changes."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from evstereo.errors import ConfigError, ShapeError
from evstereo.eval.landscape import (
    LOSSES,
    Landscape,
    LandscapeSummary,
    ShiftGrid,
    claim_verdict,
    compute_landscapes,
    landscape_mask,
    study_record,
    summarize,
)
from evstereo.eval.landscape_costs import (
    CostSettings,
    census_transform,
    error_map,
    masked_means,
    zncc,
)
from evstereo.geometry import sample_at_offset
from evstereo.losses import gradient_consistency

pytestmark = pytest.mark.usefixtures("one_thread")

H, W = 40, 72
TRUE_DISPARITY = 5.0
CURVE = ShiftGrid(max_x_px=4.0, step_x_px=0.5, max_y_px=0.0)


def texture(seed: int = 0, sigma: float = 1.5) -> torch.Tensor:
    """A smooth random texture, ``(1, 1, H, W)`` in [0, 1]."""
    t = gaussian_filter(np.random.default_rng(seed).random((H, W + 16)), sigma)[:, :W]
    return torch.tensor((t - t.min()) / (t.max() - t.min()), dtype=torch.float32)[None, None]


def right_of(left: torch.Tensor, disparity: float = TRUE_DISPARITY, dy: int = 0) -> torch.Tensor:
    """``right(x, y) = left(x + d, y - dy)``: the pair's true disparity is ``d``."""
    shifted = sample_at_offset(left, torch.full((1, 1, H, W), disparity), padding_mode="border")[0]
    return torch.roll(shifted, shifts=dy, dims=-2)


def constant(value: float) -> torch.Tensor:
    return torch.full((1, 1, H, W), value)


def summaries(left, right, reference=TRUE_DISPARITY, grid=CURVE, losses=LOSSES):
    maps = compute_landscapes(
        left, right, constant(reference), constant(reference), losses=losses, grid=grid
    )
    return {loss: summarize(land) for loss, land in maps.items()}


# -- a known shift ---------------------------------------------------------------------------------
def test_every_loss_has_its_minimum_at_the_known_shift():
    left = texture()
    got = summaries(left, right_of(left), reference=3.0)  # the truth is 2 px further
    for loss, s in got.items():
        assert abs(s.argmin_x_px - 2.0) <= 0.5, (loss, s)
        assert s.depth < 0.1, (loss, s)  # shift 0 is 2 px off: no basin there


def test_every_loss_is_clear_at_the_true_reference():
    left = texture()
    got = summaries(left, right_of(left))
    for loss, s in got.items():
        assert abs(s.argmin_x_px) <= 0.5 and s.depth > 0.3, (loss, s)
        assert s.clear_minimum_at_zero
    assert got["l1"].value_at_zero == pytest.approx(0.0, abs=1e-6)


def test_vertical_shift_is_found_by_the_heat_map():
    left = texture()
    grid = ShiftGrid(max_x_px=3.0, step_x_px=1.0, max_y_px=2.0, heat_step_x_px=1.0)
    got = summaries(
        left, right_of(left, dy=1), reference=4.0, grid=grid, losses=("l1", "ssim_grad")
    )
    for s in got.values():
        assert s.argmin_xy_px == (1.0, 1.0)


def test_ssim_grad_is_the_left_view_of_l_gd():
    left, right = texture(1), right_of(texture(1)) ** 2
    d = constant(4.0)
    valid = sample_at_offset(right, -d)[1]
    mine = masked_means(error_map("ssim_grad", left, right, d), valid)
    theirs = gradient_consistency(left, right, d)
    assert mine.item() == pytest.approx(theirs.item(), abs=1e-6)


# -- modality changes ------------------------------------------------------------------------------
def test_gamma_breaks_l1_but_not_gradient_ssim():
    left = texture()
    clean = summaries(left, right_of(left), losses=("l1", "ssim_grad"))
    gamma = summaries(left, right_of(left) ** 3, losses=("l1", "ssim_grad"))
    l1 = gamma["l1"]
    assert l1.depth < 0.5 * clean["l1"].depth or abs(l1.argmin_x_px) > 0.5
    assert not l1.clear_minimum_at_zero
    assert abs(gamma["ssim_grad"].argmin_x_px) <= 0.25
    assert gamma["ssim_grad"].depth > 0.25 > 10 * l1.depth


def test_high_pass_raises_l1_at_the_alignment_but_not_gradient_ssim():
    left = texture()
    right = right_of(left)
    low = torch.tensor(gaussian_filter(right[0, 0].numpy(), 3.0))[None, None]
    high = (0.5 + 0.5 * (right - low)).clamp(0, 1)
    clean = summaries(left, right, losses=("l1", "ssim", "ssim_grad"))
    got = summaries(left, high, losses=("l1", "ssim", "ssim_grad"))
    assert got["l1"].value_at_zero > 5 * got["l1"].value_range  # the offset swamps the dip
    assert got["l1"].depth < clean["l1"].depth
    assert abs(got["ssim_grad"].argmin_x_px) <= 0.25 and got["ssim_grad"].depth > 0.25


def test_noise_flattens_every_basin_but_keeps_gradient_ssim_at_the_alignment():
    left = texture()
    right = right_of(left)
    noisy = right + 0.05 * torch.randn(right.shape, generator=torch.Generator().manual_seed(0))
    clean = summaries(left, right)
    got = summaries(left, noisy)
    for loss in LOSSES:
        assert got[loss].value_at_zero > clean[loss].value_at_zero, loss
    assert abs(got["ssim_grad_ms"].argmin_x_px) <= 0.5
    assert abs(got["ssim_grad"].argmin_x_px) <= 0.5


def test_noise_floor_has_no_clear_basin():
    left = texture()
    noise = torch.rand((1, 1, H, W), generator=torch.Generator().manual_seed(3))
    got = summaries(left, noise, losses=("l1", "ssim", "ssim_grad"))
    assert not any(s.clear_minimum_at_zero and s.depth > 0.5 for s in got.values())


# -- the summary's definitions ---------------------------------------------------------------------
def landscape_of(curve, step=0.5) -> Landscape:
    curve = np.asarray(curve, float)
    n = len(curve) // 2
    x = np.arange(-n, n + 1) * step
    return Landscape("l1", x, curve, x, np.zeros(1), curve[None], pixels=10)


def test_summary_of_a_v_shaped_curve():
    x = np.arange(-8, 9) * 0.5
    s = summarize(landscape_of(np.abs(x)))
    assert s.argmin_x_px == 0.0
    assert s.depth == pytest.approx(1.0)  # (V(+-2) - V(0)) / V(+-2)
    assert s.basin_width_px == 8.0 and s.basin_open
    assert s.value_at_zero == 0.0 and s.value_range == 4.0


def test_basin_ends_at_the_crests_and_the_depth_takes_the_lower_side():
    x = np.arange(-8, 9) * 0.5
    curve = np.abs(x)
    curve[x >= 2] = 2.0 - (x[x >= 2] - 2.0)  # right side falls again after the crest at +2
    s = summarize(landscape_of(curve))
    assert s.basin_width_px == pytest.approx(4.0 + 2.0)  # crest at -4 (the end) and at +2
    assert s.depth == pytest.approx(1.0)
    offset = landscape_of(curve + 2.0)
    assert summarize(offset).depth == pytest.approx(2.0 / 4.0)  # (4 - 2) / 4
    curve[x == 2] = 1.0
    assert summarize(landscape_of(curve + 2.0)).depth == pytest.approx(1.0 / 3.0, abs=1e-4)


def test_flat_curve_has_zero_depth_and_a_refined_minimum():
    assert summarize(landscape_of(np.ones(9))).depth == 0.0
    x = np.arange(-4, 5) * 0.5
    s = summarize(landscape_of((x - 0.2) ** 2))
    assert s.argmin_x_px == pytest.approx(0.2, abs=1e-3)


def test_summary_rejects_a_depth_offset_outside_the_grid():
    with pytest.raises(ConfigError, match="depth offset 2.0 px is outside"):
        summarize(landscape_of(np.ones(5)))  # shifts up to 1 px


def test_claim_verdicts():
    def s(clear: bool) -> LandscapeSummary:
        return LandscapeSummary("x", 0.0 if clear else 3.0, (0.0, 0.0), 0.5, 4.0, False, 0.0, 1.0)

    base = {"l1": s(False), "l1_grad": s(False), "ssim": s(False), "ssim_grad": s(True)}
    assert claim_verdict(base) == "agrees"
    assert claim_verdict({**base, "ssim": s(True)}) == "partly"
    assert claim_verdict({**base, "ssim_grad": s(False)}) == "disagrees"
    with pytest.raises(ConfigError, match="needs the losses"):
        claim_verdict({"l1": s(True)})


def test_study_record_holds_summaries_curves_and_the_verdict():
    left = texture()
    maps = compute_landscapes(left, right_of(left), constant(5.0), grid=CURVE)
    record = study_record({"gray": maps})
    entry = record["gray"]
    assert entry["paper_claim"] == "partly"  # same modality: every loss finds the alignment
    assert set(entry["losses"]) == set(LOSSES)
    assert len(entry["losses"]["l1"]["curve"]) == len(CURVE.x_px) == 17


# -- the pixels, the grid and the costs ------------------------------------------------------------
def test_mask_keeps_matches_inside_at_every_shift_and_drops_occlusions():
    grid = ShiftGrid(max_x_px=2.0, step_x_px=1.0, max_y_px=1.0)
    d = constant(3.0)
    d[..., 10, 40] = float("nan")
    mask = landscape_mask(d, grid)
    assert not mask[..., :, :5].any()  # x - 3 - 2 < 0 at some shift
    assert mask[..., 1:-1, 5:].sum() == (H - 2) * (W - 5) - 1  # all but the unknown pixel
    assert not mask[..., 0, :].any() and not mask[..., -1, :].any()
    d_right = constant(3.0)
    d_right[..., 20, 30] = 9.0  # disagrees with the left view at x = 33
    occluded = landscape_mask(constant(3.0), grid, d_right)
    assert not occluded[0, 0, 20, 33] and occluded[0, 0, 20, 34]


def test_shift_grid_axes_and_errors():
    grid = ShiftGrid(max_x_px=1.0, step_x_px=0.25, max_y_px=1.0, heat_step_x_px=0.5)
    assert grid.x_px.tolist() == [-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0]
    assert grid.heat_x_px.tolist() == [-1.0, -0.5, 0.0, 0.5, 1.0]
    assert grid.y_px.tolist() == [-1.0, 0.0, 1.0]
    with pytest.raises(ConfigError, match="multiple of step_x_px"):
        ShiftGrid(step_x_px=0.25, heat_step_x_px=0.3)
    with pytest.raises(ConfigError, match="must be > 0"):
        ShiftGrid(step_x_px=0.0)


def test_compute_landscapes_errors():
    left = texture()
    with pytest.raises(ConfigError, match="unknown losses"):
        compute_landscapes(left, left, constant(1.0), losses=("l2",), grid=CURVE)
    with pytest.raises(ShapeError, match="one grid"):
        compute_landscapes(left, left[..., :-1], constant(1.0), grid=CURVE)
    with pytest.raises(ConfigError, match="smaller --max-shift-px"):
        compute_landscapes(left, left, constant(W - 2.0), grid=CURVE)


def test_heat_map_row_zero_is_the_curve():
    left = texture()
    grid = ShiftGrid(max_x_px=2.0, step_x_px=0.5, max_y_px=1.0, heat_step_x_px=1.0)
    land = compute_landscapes(left, right_of(left), constant(5.0), losses=("ssim",), grid=grid)[
        "ssim"
    ]
    assert land.heat.shape == (3, 5) and land.curve.shape == (9,)
    np.testing.assert_allclose(land.heat[1], land.curve[::2])


def test_census_and_zncc_known_values():
    image = torch.tensor([[[[0.0, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 8.0]]]])
    bits = census_transform(image, window=3)
    assert bits.shape == (1, 8, 3, 3)
    assert bits[0, :, 1, 1].tolist() == [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    x = texture()
    np.testing.assert_allclose(zncc(x, 2 * x + 0.3)[..., 4:-4, 4:-4], 1.0, atol=0.03)
    np.testing.assert_allclose(zncc(x, 1 - x)[..., 4:-4, 4:-4], -1.0, atol=1e-3)
    with pytest.raises(ConfigError, match="odd and positive"):
        CostSettings(census_window=4)
    with pytest.raises(ConfigError, match="unknown single-scale loss"):
        error_map("ssim_grad_ms", x, x, constant(0.0))


# -- right inputs from events ----------------------------------------------------------------------
def test_right_inputs_shapes_and_ranges(rng):
    from evstereo.eval.landscape_inputs import count_image, event_windows, right_inputs
    from evstereo.testing import random_events

    events = random_events(rng, 3000, 20, 30, span_us=100_000)
    windows, last, window_us = event_windows(events, t_end_us=100_000, window_ms=25, history=2)
    assert windows.shape == (3, 5, 20, 30) and window_us == 25_000.0
    assert last.t.min() >= 75_000 and last.t.max() < 100_000
    got = right_inputs(windows, last, window_us=window_us, names=("filter", "voxel", "count"))
    assert got["voxel"].shape == (1, 5, 20, 30)
    assert torch.equal(got["voxel"][0], windows[-1])
    for name in ("filter", "count"):
        assert got[name].shape == (1, 1, 20, 30)
        assert 0.0 <= got[name].min() and got[name].max() <= 1.0
    counts = count_image(last)
    assert counts.max() == 1.0 and (counts > 0).sum() > 0
    with pytest.raises(ConfigError, match="unknown right inputs"):
        right_inputs(windows, last, window_us=window_us, names=("gray",))


def test_event_windows_and_study_errors(rng):
    from evstereo.errors import EmptyWindowError
    from evstereo.eval.landscape_inputs import event_windows, study_recording
    from evstereo.testing import random_events

    events = random_events(rng, 500, 20, 30, span_us=50_000)
    with pytest.raises(EmptyWindowError, match="no events in the window"):
        event_windows(events, t_end_us=500_000)
    image = np.zeros((20, 30), np.float32)
    with pytest.raises(ConfigError, match="needs a reference"):
        study_recording(image, events)
    with pytest.raises(ConfigError, match="'model' needs a model"):
        study_recording(image, events, disparity_left=np.ones((20, 30)), names=("model",))
    with pytest.raises(ShapeError, match="rectify"):
        study_recording(np.zeros((21, 30)), events, disparity_left=np.ones((21, 30)))


@pytest.mark.slow
def test_real_pair_gray_control_finds_the_alignment(shared_data):
    from evstereo.eval.landscape_inputs import left_tensor
    from evstereo.eval.real_cases import DEFAULT_SCALES, build_case

    scene = "middlebury2003-cones"
    case = build_case(shared_data / "stereo" / scene, "pan", "clean", DEFAULT_SCALES[scene][0])
    gray = left_tensor(case.pair.right)
    plane = [torch.from_numpy(d)[None, None] for d in (case.disparity, case.pair.disparity_right)]
    maps = compute_landscapes(left_tensor(case.left), gray, *plane, grid=CURVE)
    for loss, land in maps.items():
        s = summarize(land)
        assert abs(s.argmin_x_px) <= 0.5 and s.clear_minimum_at_zero, (loss, s)
