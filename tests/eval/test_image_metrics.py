"""Image quality: PSNR and SSIM as scikit-image defines them, the luminance PSNR, masks."""

from __future__ import annotations

import numpy as np
import pytest
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

from evstereo.errors import ShapeError
from evstereo.eval.image_metrics import LUMA_WEIGHTS, image_quality


def test_matches_scikit_image_without_a_mask(rng):
    a = rng.random((40, 50, 3))
    b = np.clip(a + 0.05 * rng.standard_normal(a.shape), 0, 1)
    q = image_quality(a, b)
    assert q["psnr"] == pytest.approx(peak_signal_noise_ratio(a, b, data_range=1.0))
    assert q["ssim"] == pytest.approx(structural_similarity(a, b, channel_axis=-1, data_range=1.0))
    assert q["psnr_y"] == pytest.approx(
        peak_signal_noise_ratio(a @ LUMA_WEIGHTS, b @ LUMA_WEIGHTS, data_range=1.0)
    )


def test_luminance_psnr_ignores_a_change_of_colour_at_equal_luminance():
    a = np.full((16, 16, 3), 0.5)
    b = a.copy()
    b[..., 0] += 0.1 * 0.587  # redder and less green, the luminance unchanged
    b[..., 1] -= 0.1 * 0.299
    q = image_quality(a, b)
    assert q["psnr_y"] == float("inf") and q["psnr"] < 40


def test_mask_scores_only_its_pixels():
    a = np.zeros((20, 20))
    b = a.copy()
    b[:, :5] = 1.0  # a ruined strip
    mask = np.ones((20, 20), bool)
    mask[:, :5] = False
    assert image_quality(a, b, mask)["psnr"] == float("inf")
    assert image_quality(a, b)["psnr"] == pytest.approx(10 * np.log10(4.0))
    assert image_quality(a, b, mask)["ssim"] > image_quality(a, b)["ssim"]


def test_errors():
    with pytest.raises(ShapeError, match="one"):
        image_quality(np.zeros((4, 4)), np.zeros((4, 5)))
    with pytest.raises(ShapeError, match="mask"):
        image_quality(np.zeros((8, 8)), np.zeros((8, 8)), np.zeros((8, 8), bool))


def test_luminance_only_bound_restores_luminance_and_keeps_the_colour_ratios(rng):
    from evstereo.eval.image_metrics import luminance_only_bound

    sharp = rng.uniform(0.2, 0.45, (8, 8, 3))
    blurred = sharp[:, ::-1] * 0.8 + 0.15  # another colour at each pixel, nothing clips
    out = luminance_only_bound(blurred, sharp).astype(np.float64)
    lin = lambda x: x**2.2  # noqa: E731
    np.testing.assert_allclose(lin(out) @ LUMA_WEIGHTS, lin(sharp) @ LUMA_WEIGHTS, rtol=1e-4)
    ratio = lin(out) / lin(blurred)  # one factor for the three channels
    np.testing.assert_allclose(ratio, ratio[..., :1].repeat(3, axis=-1), rtol=1e-4)
    with pytest.raises(ShapeError):
        luminance_only_bound(blurred[..., 0], sharp[..., 0])
