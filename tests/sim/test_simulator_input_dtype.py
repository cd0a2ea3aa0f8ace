"""Float64, float16 and non-contiguous input on the numba backend: converted run by run into a
reused buffer, the same bytes as float32 input converted whole (and as the numpy backend)."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.errors import ShapeError
from evstereo.sim import EventSimulator, threaded
from evstereo.sim.presets import PRESETS
from tests.sim.test_simulator import _hard_sequence, _structured_bytes


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("name", ["clean", "v2e_default"])
def test_float64_and_strided_input_give_the_float32_bytes(rng, monkeypatch, name, threads):
    from evstereo.sim import simulator

    monkeypatch.setattr(simulator, "_run_length", lambda n_px, blocks: 3)  # several runs
    monkeypatch.setattr(threaded, "MIN_WORK", 0)
    frames, times = _hard_sequence(rng, 14)
    wide = np.repeat(frames.astype(np.float64), 2, axis=2)[:, :, ::2]  # strided float64 view
    assert not wide.flags.c_contiguous and np.array_equal(wide, frames)
    results = {}
    for label, x in {
        "float32": frames.astype(np.float32),
        "float64": frames.astype(np.float64),
        "strided": wide,
        "float16 as float32": frames.astype(np.float16).astype(np.float32),
        "float16": frames.astype(np.float16),
    }.items():
        sim = EventSimulator(PRESETS[name], *frames.shape[1:], seed=3, threads=threads)
        results[label] = _structured_bytes(sim.simulate(x, times))
    reference = EventSimulator(PRESETS[name], *frames.shape[1:], seed=3, backend="numpy")
    expected = _structured_bytes(reference.simulate(frames.astype(np.float64), times))
    assert len(expected) > 1000
    assert results["float32"] == results["float64"] == results["strided"] == expected
    assert results["float16"] == results["float16 as float32"]


def test_bad_values_in_a_later_run_still_raise(rng, monkeypatch):
    from evstereo.sim import simulator

    monkeypatch.setattr(simulator, "_run_length", lambda n_px, blocks: 2)
    frames, times = _hard_sequence(rng, 8)
    bad = frames.astype(np.float64)
    bad[6, 1, 1] = 1.5
    sim = EventSimulator(PRESETS["clean"], *frames.shape[1:], seed=0)
    with pytest.raises(ShapeError, match="must lie in"):
        sim.simulate(bad, times)
