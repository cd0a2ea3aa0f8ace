"""Tests of edge-sgbm, the classical cross-modal matcher."""

from __future__ import annotations

import functools

import cv2
import numpy as np
import pytest

from evstereo.errors import ConfigError, EmptyWindowError, ShapeError
from evstereo.eval.edge_sgbm import EdgeSgbm, event_image, log_gradient_magnitude
from evstereo.events import Events
from evstereo.sim.moving_image import events_of_moving_image, trajectory


@functools.cache
def textured_pair(disparity: int = 6, height: int = 48, width: int = 96):
    """A smooth random texture as the right image, the left shifted by ``disparity``."""
    rng = np.random.default_rng(3)
    noise = rng.random((height, width)).astype(np.float32)
    right = cv2.GaussianBlur(noise, (0, 0), 1.5)
    right = (right - right.min()) / (right.max() - right.min()) * 0.8 + 0.1
    left = np.roll(right, disparity, axis=1)  # left(x) = right(x - d)
    path = trajectory("jitter", height, width, duration_ms=80.0, seed=1)
    events = events_of_moving_image(right, path, preset="clean", seed=0)
    return left, events, int(path.t_us[-1]) + 1


def test_log_gradient_of_a_ramp_and_a_flat_image() -> None:
    x = np.arange(32, dtype=np.float64)
    ramp = np.exp(0.05 * x)[None].repeat(16, 0) / np.exp(0.05 * 31)  # log is linear in x
    grad = log_gradient_magnitude(ramp.astype(np.float32), sigma_px=0)
    assert grad.shape == (16, 32) and grad.dtype == np.float32
    # away from the border, |d/dx log(I + 1/255)| is close to 0.05 (the offset bends it slightly)
    assert 0.04 < float(np.median(grad[4:-4, 4:-4])) < 0.051
    assert np.allclose(log_gradient_magnitude(np.full((8, 8), 0.5, np.float32)), 0.0, atol=1e-6)
    with pytest.raises(ShapeError, match=r"\(H, W\)"):
        log_gradient_magnitude(np.zeros((4, 4, 2)))


def test_event_images() -> None:
    ev = Events(
        x=[0, 0, 1, 2], y=[0, 0, 0, 1], t=[10, 20, 90, 99], p=[1, -1, 1, 1], height=2, width=3
    )
    counts = event_image(ev, 100, 100, "count")
    assert counts.tolist() == [[2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    window_only = event_image(ev, 100, 20, "count")  # [80, 100): the last two
    assert window_only.sum() == 2.0
    surface = event_image(ev, 100, 100, "time-surface")
    assert surface[1, 2] == pytest.approx(np.exp(-1 / 25))  # t_last 99, tau 25
    assert surface[0, 0] == pytest.approx(np.exp(-80 / 25))  # the later of its two events
    assert surface[1, 0] == 0.0
    with pytest.raises(ConfigError, match="unknown event image"):
        event_image(ev, 100, 100, "voxel")  # type: ignore[arg-type]


def test_edge_sgbm_finds_a_constant_disparity() -> None:
    left, events, t_end = textured_pair(disparity=6)
    for kind in ("count", "time-surface"):
        matcher = EdgeSgbm(max_disp_px=16, event_image=kind, window_ms=30.0)
        d_left, d_right = matcher.predict(left, events, t_end_us=t_end)
        assert d_left.shape == d_right.shape == left.shape and d_left.dtype == np.float32
        assert abs(float(np.median(d_right[8:-8, 8:-24])) - 6.0) < 1.0, kind
        assert matcher.predict(left, events, t_end_us=t_end, both=False)[1] is None
        np.testing.assert_array_equal(matcher.disparity(left, events, t_end_us=t_end), d_left)
        assert np.isfinite(d_left).all()
        inner = d_left[8:-8, 24:-8]
        assert abs(float(np.median(inner)) - 6.0) < 1.0, kind
    sparse, _ = EdgeSgbm(max_disp_px=16, fill=False).predict(left, events, t_end_us=t_end)
    assert np.isnan(sparse).any() and np.isfinite(sparse).any()
    assert EdgeSgbm().describe() == "edge-sgbm (log-gradient vs count)"
    assert EdgeSgbm().params()["invalid"] == "filled_horizontal"


def test_edge_sgbm_errors() -> None:
    left, events, t_end = textured_pair()
    with pytest.raises(ShapeError, match="rectify"):
        EdgeSgbm().predict(left[:, :-2], events)
    with pytest.raises(EmptyWindowError, match="no events"):
        EdgeSgbm().predict(left, events, t_end_us=t_end + 10**7)
    with pytest.raises(ConfigError, match="unknown event image"):
        EdgeSgbm(event_image="frames")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="block_size"):
        EdgeSgbm(block_size=4)


@pytest.fixture(scope="module")
def synthetic_set(tmp_path_factory):
    from evstereo.sim.dataset import SimConfig, generate_dataset

    config = SimConfig(
        name="tiny-edge", family="target", height=32, width=48, sequences=1, frames=2,
        fps=25.0, exposure_ms=6.0, lead_ms=50.0, supersample=1, right_supersample=1,
        seed=21, preview=False,
    )  # fmt: skip
    out = tmp_path_factory.mktemp("synth-edge")
    generate_dataset(config, out)
    return out


def test_edge_sgbm_in_eval_stereo(synthetic_set, tmp_path) -> None:
    import json

    from evstereo.cli import main
    from evstereo.eval.stereo_eval import evaluate_stereo

    result = evaluate_stereo("edge-sgbm", synthetic_set)
    assert result["model"] == "edge-sgbm" and result["n_frames"] == 2
    assert 0 <= result["epe"] < 48 and 0 <= result["bad3"] <= result["bad1"] <= 1
    assert result["edge-sgbm"]["event_image"] == "count"
    assert result["right_input"] == "events (count)"
    with pytest.raises(ConfigError, match="sgbm only"):
        evaluate_stereo("edge-sgbm", synthetic_set, right="voxel")
    out = tmp_path / "edge.json"
    argv = ["eval", "stereo", "--model", "edge-sgbm", "--data", str(synthetic_set)]
    assert main([*argv, "--json", str(out)]) == 0
    assert json.loads(out.read_text())["epe"] == pytest.approx(result["epe"])
