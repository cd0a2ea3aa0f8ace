"""Tests of the reconstruction evaluation: affine fit, per-frame metrics, summaries."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from evstereo.errors import ConfigError, FormatError, ShapeError
from evstereo.recon import build
from evstereo.recon.evaluate import (
    METRIC_KEYS,
    affine_fit,
    evaluate,
    frame_metrics,
    resolve_reconstructor,
)
from tests.recon.tiny_sets import FRAMES, write_tiny_set


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory) -> Path:
    return write_tiny_set(tmp_path_factory.mktemp("recon-eval") / "tiny")


def test_affine_fit_recovers_scale_and_offset(rng):
    target = rng.random((3, 8, 9)).astype(np.float32) * 0.5 + 0.2
    pred = (target - 0.2) * 3.0 - 1.0  # any affine image of the target
    np.testing.assert_allclose(affine_fit(pred, target), target, atol=1e-5)
    flat = np.full((1, 4, 4), 0.3, np.float32)
    np.testing.assert_allclose(affine_fit(flat, target[:1, :4, :4]), target[:1, :4, :4].mean())
    with pytest.raises(ShapeError, match="one shape"):
        affine_fit(pred, target[:2])


def test_frame_metrics_known_values(rng):
    target = rng.random((2, 16, 16)).astype(np.float32)
    same = frame_metrics(target, target)
    assert set(same) == set(METRIC_KEYS)
    np.testing.assert_allclose(same["ssim"], 1.0, atol=1e-5)
    np.testing.assert_allclose(same["mse"], 0.0, atol=1e-12)
    scaled = frame_metrics(0.5 * target, target)
    assert np.all(scaled["ssim"] < 0.99) and np.all(scaled["mse"] > 0.01)
    np.testing.assert_allclose(scaled["ssim_affine"], 1.0, atol=1e-4)
    constant = frame_metrics(np.full_like(target, 0.5), target)
    assert np.all(constant["ssim"] < 0.05)


def test_evaluate_filter_summary(tiny_set):
    summary = evaluate("filter", str(tiny_set))
    assert summary["model"] == "filter" and summary["mode"] == "stream"
    assert summary["frames"] == 2 * FRAMES and summary["sequences"] == 2
    for key in ("ssim", "ssim_affine"):
        assert -1.0 <= summary[key] <= 1.0
    for key in ("mse", "mse_affine"):
        assert 0.0 <= summary[key] <= 1.0
    assert summary["mse_affine"] <= summary["mse"] + 1e-6
    names = [s["name"] for s in summary["per_sequence"]]
    assert names == ["tiny/seq_00000", "tiny/seq_00001"]
    assert all(s["frames"] == FRAMES for s in summary["per_sequence"])
    json.dumps(summary)  # plain data


def test_evaluate_net_object_and_window_mode(tiny_set):
    torch.manual_seed(0)
    rec = build("firenet", pretrained=False, base_channels=4)
    stream = evaluate(rec, [str(tiny_set)], max_sequences=1)
    single = evaluate(rec, [str(tiny_set)], max_sequences=1, window_ms=15.0)
    assert stream["model"] == "firenet" and stream["frames"] == FRAMES
    assert single["mode"] == "window_15ms" and single["frames"] == FRAMES
    assert stream["ssim"] != single["ssim"]


def test_window_mode_with_history_steps_through_the_earlier_windows(tiny_set):
    from evstereo.recon.data import load_sequences, window_voxel
    from evstereo.recon.evaluate import reconstruct_sequence

    torch.manual_seed(0)
    rec = build("firenet", pretrained=False, base_channels=4)
    seq = load_sequences([str(tiny_set)], limit=1)[0]
    got = reconstruct_sequence(rec, seq, window_ms=10.0, history=2)
    assert got.shape == (FRAMES, *seq.targets.shape[1:])
    t = int(seq.frame_t_us[-1])
    voxels = np.stack(
        [
            window_voxel(seq.events, end - 10_000, end, rec.num_bins)
            for end in (t - 20_000, t - 10_000, t)
        ]
    )
    expected = rec.run_windows(torch.from_numpy(voxels)[None], duration_us=10_000.0)
    np.testing.assert_array_equal(got[-1], expected[0, 0].numpy())
    fresh = reconstruct_sequence(rec, seq, window_ms=10.0)
    assert not np.array_equal(got[-1], fresh[-1])
    summary = evaluate(rec, [str(tiny_set)], max_sequences=1, window_ms=10.0, history=2)
    assert summary["mode"] == "window_10ms_history2"
    with pytest.raises(ConfigError, match="history 2 needs a window_ms"):
        reconstruct_sequence(rec, seq, history=2)


def test_bad_model_and_data(tmp_path, tiny_set):
    with pytest.raises(ConfigError, match="unknown model 'nope'"):
        resolve_reconstructor("nope")
    with pytest.raises(FormatError, match="index.json is missing"):
        evaluate("filter", str(tmp_path / "missing"))
