"""The renderer: exact disparity, slanted ramps, z-buffer, anti-aliasing, photometry, and the
consistency of the two views (warp and left-right check)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from evstereo.geometry.warp import left_right_consistency, warp_right_to_left
from evstereo.sim.render import (
    Photometry,
    disparity_of,
    max_image_speed_px_s,
    render_view,
    steps_for_motion,
)
from evstereo.sim.rig import StereoRig
from evstereo.sim.scene import EgoMotion, Layer, Scene, _slanted_axes, generate_scene

RIG = StereoRig(height=24, width=32, focal_px=30.0, baseline_m=0.2, cx=15.5, cy=11.5)


def flat(value: float, size: int = 16) -> np.ndarray:
    return np.full((size, size, 3), value, np.float32)


def background(depth: float, value: float = 0.5, **kw) -> Layer:
    return Layer(flat(value), 0.05, shape="full", origin_m=np.array([0.0, 0.0, depth]), **kw)


def square(depth: float, value: float, half: float, x: float = 0.0) -> Layer:
    return Layer(
        flat(value),
        0.05,
        shape="rect",
        half_extent_m=(half, half),
        origin_m=np.array([x, 0.0, depth]),
    )


@pytest.mark.parametrize("camera", ["left", "right"])
def test_plane_at_known_depth_gives_f_b_over_z(camera):
    scene = Scene(layers=(background(3.0),))
    view = render_view(scene, RIG, 0.0, camera=camera)
    disparity = disparity_of(view.depth_m, RIG)
    assert disparity.shape == (24, 32) and disparity.dtype == np.float32
    assert np.allclose(disparity, 30.0 * 0.2 / 3.0, atol=1e-5)
    assert np.all(view.layer == 0)


def test_slanted_plane_gives_a_linear_ramp():
    u_axis, v_axis = _slanted_axes(np.deg2rad(30.0), np.deg2rad(-10.0))
    scene = Scene(layers=(background(2.0, u_axis=u_axis, v_axis=v_axis),))
    disparity = disparity_of(render_view(scene, RIG, 0.0).depth_m, RIG).astype(np.float64)
    yy, xx = np.mgrid[0:24, 0:32]
    design = np.column_stack([xx.ravel(), yy.ravel(), np.ones(xx.size)])
    coef, *_ = np.linalg.lstsq(design, disparity.ravel(), rcond=None)
    residual = disparity.ravel() - design @ coef
    assert np.abs(residual).max() < 1e-4
    assert abs(coef[0]) > 0.01 and abs(coef[1]) > 0.001  # it does vary in x and y
    # the plane's centre pixel has the plane origin's disparity
    assert coef @ [15.5, 11.5, 1.0] == pytest.approx(30.0 * 0.2 / 2.0, rel=1e-6)


def test_z_buffer_nearer_layer_wins_in_any_order():
    far, near = square(2.0, 0.2, 0.8), square(1.0, 0.9, 0.2)
    for layers in ((background(5.0), far, near), (background(5.0), near, far)):
        view = render_view(Scene(layers=layers), RIG, 0.0, color=False)
        centre = view.layer[11:13, 15:17]
        assert np.all(np.array(layers, dtype=object)[centre] == near)
        assert view.image[12, 16] == pytest.approx(0.9, abs=1e-6)
        assert disparity_of(view.depth_m, RIG)[12, 16] == pytest.approx(6.0, abs=1e-5)
    # far square visible around the near one, background at the corners
    assert disparity_of(view.depth_m, RIG)[12, 16 + 8] == pytest.approx(3.0, abs=1e-5)
    assert disparity_of(view.depth_m, RIG)[0, 0] == pytest.approx(1.2, abs=1e-5)


def test_anti_aliased_intensity_and_sharp_disparity_at_edges():
    # a square edge at x = 0.11 m, depth 1 m -> column 15.5 + 3.3 = 18.8 (inside pixel 19)
    layers = (background(4.0, 0.0), square(1.0, 1.0, 0.11))
    scene = Scene(layers=layers)
    sharp = render_view(scene, RIG, 0.0, supersample=1, color=False)
    smooth = render_view(scene, RIG, 0.0, supersample=3, color=False)
    row = 11
    values = smooth.image[row, 10:22]
    assert set(np.unique(sharp.image)) <= {0.0, 1.0}
    mixed = (values > 0.05) & (values < 0.95)
    assert mixed.any(), "the box filter should mix the two layers at the edge"
    disparity = disparity_of(smooth.depth_m, RIG)[row]
    assert set(np.round(np.unique(disparity), 4)) <= {1.5, 6.0}  # never an average


def test_photometry_round_trip():
    photometry = Photometry(left_gain=0.9, left_gamma=2.2, right_gain=0.7)
    radiance = np.random.default_rng(0).uniform(0, 1, (5, 3)).astype(np.float32)
    left = photometry.left_response(radiance)
    assert left.dtype == np.float32 and np.all(left >= 0) and np.all(left <= 1)
    from evstereo.sim.textures import luminance

    expected = photometry.right_response(luminance(radiance))
    assert np.allclose(photometry.left_as_right(left), expected, atol=1e-5)


def test_bad_arguments():
    scene = Scene(layers=(background(3.0),))
    with pytest.raises(ValueError, match="camera must be 'left' or 'right'"):
        render_view(scene, RIG, 0.0, camera="middle")
    with pytest.raises(ValueError, match="supersample must be >= 1"):
        render_view(scene, RIG, 0.0, supersample=0)


def test_image_speed_of_a_known_motion():
    static = Scene(layers=(background(2.0),))
    assert max_image_speed_px_s(static, RIG, 0.0, 0.1) == pytest.approx(0.0, abs=1e-6)
    moving = Scene(layers=(background(2.0),), ego=EgoMotion(velocity_m_s=(1.0, 0.0, 0.0)))
    assert max_image_speed_px_s(moving, RIG, 0.0, 0.1) == pytest.approx(30.0 / 2.0, rel=1e-3)
    assert steps_for_motion(15.0, 0.04, 0.5) == 2
    assert steps_for_motion(0.0, 0.04) == 1


@pytest.fixture(scope="module")
def stereo_pair():
    rig = StereoRig.preset("cpu").resized(48, 60)
    scene = generate_scene("target", rig, seed=3)
    left = render_view(scene, rig, 0.05, camera="left", supersample=3)
    right = render_view(scene, rig, 0.05, camera="right", supersample=3, color=False)
    return rig, left, right


def test_left_right_check_passes_outside_occlusions(stereo_pair):
    rig, left, right = stereo_pair
    d_left = torch.from_numpy(disparity_of(left.depth_m, rig))[None, None]
    d_right = torch.from_numpy(disparity_of(right.depth_m, rig))[None, None]
    assert torch.isfinite(d_left).all() and torch.isfinite(d_right).all()
    visible = left_right_consistency(d_left, d_right, threshold_px=1.0)[0, 0].numpy()
    inside = np.arange(rig.width)[None, :] - d_left[0, 0].numpy() >= 0
    assert visible[inside].mean() > 0.85
    # where the check passes, the disparities agree far more tightly than the threshold
    d_back, _ = warp_right_to_left(d_right, d_left)
    diff = (d_left - d_back).abs()[0, 0].numpy()[visible & _away_from_edges(left.layer)]
    assert np.median(diff) < 1e-3
    # pixels that fail are occluded: the right view sees a nearer surface there
    failing = ~visible & inside
    if failing.any():
        assert np.mean(d_back[0, 0].numpy()[failing] > d_left[0, 0].numpy()[failing]) > 0.8


def test_right_gray_warped_by_left_disparity_reproduces_left_luminance(stereo_pair):
    rig, left, right = stereo_pair
    photometry = Photometry()
    left_rgb = photometry.left_response(left.image)
    right_gray = photometry.right_response(right.image)
    d_left = torch.from_numpy(disparity_of(left.depth_m, rig))[None, None]
    d_right = torch.from_numpy(disparity_of(right.depth_m, rig))[None, None]
    warped, valid = warp_right_to_left(torch.from_numpy(right_gray)[None, None], d_left)
    mask = (left_right_consistency(d_left, d_right, 1.0) & valid)[0, 0].numpy()
    mask &= _away_from_edges(left.layer)
    expected = photometry.left_as_right(left_rgb)
    error = np.abs(warped[0, 0].numpy() - expected)[mask]
    assert mask.mean() > 0.5
    assert np.median(error) < 0.01
    assert np.mean(error < 0.05) > 0.9
    # and the check can fail: without the disparity the views disagree
    unwarped = np.abs(right_gray - expected)[mask]
    assert np.median(unwarped) > 2 * np.median(error)


def _away_from_edges(layer: np.ndarray, radius: int = 2) -> np.ndarray:
    """True where the layer index is constant in a (2r+1)^2 neighbourhood."""
    from scipy.ndimage import maximum_filter, minimum_filter

    size = 2 * radius + 1
    return maximum_filter(layer, size) == minimum_filter(layer, size)
