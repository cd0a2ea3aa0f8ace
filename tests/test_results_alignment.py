"""scripts/results_alignment.py's disparity sources: edge-sgbm beside the stereo models."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from evstereo.testing import random_events

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def script(load_script):
    return load_script("results_alignment")


def test_edge_sgbm_is_a_disparity_source_with_both_views(script):
    from evstereo.eval.edge_sgbm import EdgeSgbm

    rng = np.random.default_rng(0)
    events = random_events(rng, n=4000, height=48, width=64, span_us=60_000)
    left = rng.random((48, 64, 3)).astype(np.float32)
    d_right, d_left, label = script.predicted_disparity(
        "model:edge-sgbm", left, None, events, 55_000
    )
    assert d_left.shape == d_right.shape == (48, 64)
    assert label.startswith("edge-sgbm (")
    direct_left, direct_right = EdgeSgbm().predict(
        left, events.window(5_000, 55_000), t_end_us=55_000, window_ms=50.0
    )
    np.testing.assert_array_equal(d_left, direct_left)
    np.testing.assert_array_equal(d_right, direct_right)


def test_an_unknown_source_is_refused(script):
    with pytest.raises(ValueError, match="must be sgbm, model:<name> or adapt:<name>"):
        script.predicted_disparity("magic", None, None, None, 0)


def test_adapt_source_adapts_on_the_frame_and_reads_no_truth(script, monkeypatch):
    import evstereo.train.adapt as adapt_module

    calls = []
    real_adapt = adapt_module.adapt

    def spy(model, samples, config, **kw):
        calls.append((model, len(samples), samples[0].t_end_us, config.minutes))
        return real_adapt(model, samples, config, **kw)

    monkeypatch.setattr(adapt_module, "adapt", spy)
    monkeypatch.setattr(script, "ADAPT_STEPS", 1)
    rng = np.random.default_rng(1)
    events = random_events(rng, n=6000, height=48, width=64, span_us=120_000)
    left = rng.random((48, 64, 3)).astype(np.float32)
    d_right, d_left, label = script.predicted_disparity(
        "adapt:default", left, None, events, 110_000
    )
    assert calls == [("default", 1, 110_000, None)]
    assert d_left.shape == d_right.shape == (48, 64) and np.isfinite(d_left).all()
    assert label.startswith("default adapted on the frame (1 steps; aanet (recon:firenet")
    assert label.endswith("))")
