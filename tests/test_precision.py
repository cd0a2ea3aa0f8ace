"""``precision="bfloat16"``: the stereo net under autocast, its reconstructor in bfloat16, and
the ``--precision`` option of ``predict`` and ``predict-recording``."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from evstereo.errors import ConfigError
from evstereo.eval.matcher import build_matcher
from evstereo.pipeline import StereoPipeline, shipped_stereo_path
from evstereo.stereo.deform import deform_conv2d
from evstereo.testing import random_events

needs_default = pytest.mark.skipif(
    not shipped_stereo_path("default").is_file(), reason="no default model ships"
)


def test_deformable_convolution_takes_bfloat16_inputs_in_float32() -> None:
    g = torch.Generator().manual_seed(0)
    x = torch.rand(1, 4, 6, 7, generator=g)
    offset = torch.rand(1, 18, 6, 7, generator=g) - 0.5
    mask = torch.rand(1, 9, 6, 7, generator=g)
    weight = torch.rand(3, 4, 3, 3, generator=g)
    with torch.no_grad():
        exact = deform_conv2d(x, offset, weight, mask=mask, padding=1, dilation=1)
        halved = deform_conv2d(
            x.bfloat16(), offset.bfloat16(), weight, mask=mask.bfloat16(), padding=1, dilation=1
        )
    assert halved.dtype == torch.float32 and halved.shape == exact.shape == (1, 3, 6, 7)
    assert float((halved - exact).abs().max()) < 0.05 * float(exact.abs().max())


def test_unknown_precisions_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="unknown precision 'float16'; known: float32, bfloat16"):
        StereoPipeline.load("default", precision="float16")
    with pytest.raises(ConfigError, match="applies to a stereo model; 'sgbm' is a classical"):
        build_matcher("sgbm", precision="bfloat16")


@needs_default
def test_bfloat16_prediction_stays_within_a_fraction_of_a_pixel() -> None:
    torch.set_num_threads(1)
    rng = np.random.default_rng(3)
    left = rng.random((48, 64, 3)).astype(np.float32)
    events = random_events(rng, n=20_000, height=48, width=64, span_us=100_000)
    exact = StereoPipeline.load("default")
    fast = build_matcher("default", precision="bfloat16")
    assert fast.precision == "bfloat16" and fast.reconstructor.precision == "bfloat16"
    d_exact, r_exact = exact.predict(left, events)
    d_fast, r_fast = fast.predict(left, events)
    assert d_fast.dtype == r_fast.dtype == np.float32 and d_fast.shape == (48, 64)
    assert float(np.abs(d_fast - d_exact).mean()) < 0.25
    assert float(np.abs(r_fast - r_exact).mean()) < 0.25
    assert not np.array_equal(d_fast, d_exact)  # bfloat16 did run
    assert np.allclose(fast.disparity(left, events), d_fast, atol=1e-5)


@needs_default
def test_predict_cli_takes_the_precision(tmp_path, capsys) -> None:
    from evstereo.cli import main
    from evstereo.events import write
    from evstereo.viz import save_png

    rng = np.random.default_rng(4)
    save_png(tmp_path / "left.png", rng.random((32, 48, 3)).astype(np.float32))
    write(random_events(rng, n=5_000, height=32, width=48, span_us=60_000), tmp_path / "ev.h5")
    argv = ["predict", "--left", str(tmp_path / "left.png"), "--events", str(tmp_path / "ev.h5")]
    assert main([*argv, "--out", str(tmp_path / "d.npy"), "--precision", "bfloat16"]) == 0
    assert np.load(tmp_path / "d.npy").shape == (32, 48)
    assert main([*argv, "--out", str(tmp_path / "e.npy"), "--precision", "half"]) == 2
    assert "unknown precision 'half'" in capsys.readouterr().err
    assert not (tmp_path / "e.npy").exists()
