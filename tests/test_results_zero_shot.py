"""scripts/results_zero_shot.py: its representations and its page."""

from __future__ import annotations

import numpy as np


def test_representations_are_images_in_the_unit_range(load_script, rng):
    zero_shot = load_script("results_zero_shot")
    gray = rng.random((12, 16)).astype(np.float32)
    recon = (0.2 * rng.random((12, 16))).astype(np.float32)
    count = rng.poisson(2.0, (12, 16)).astype(np.float32)
    reps = zero_shot.representations(gray, recon, count)
    assert list(reps) == list(zero_shot.REPRESENTATIONS)
    for left, right in reps.values():
        for image in (left, right):
            assert image.shape == (12, 16) and image.dtype == np.float32
            assert image.min() >= 0.0 and image.max() <= 1.0
    matched = reps["gray | recon matched"][1]
    assert abs(matched.mean() - gray.mean()) < 0.05  # the reconstruction's level set to the left's


def test_unit_divides_by_the_percentile_and_clips(load_script):
    zero_shot = load_script("results_zero_shot")
    out = zero_shot.unit(np.array([0.0, 1.0, 3.0, 100.0]), q=50)
    np.testing.assert_allclose(out, [0.0, 0.5, 1.0, 1.0], atol=1e-5)


def test_page_lists_every_row_per_split(load_script):
    zero_shot = load_script("results_zero_shot")
    rows = {r: {"epe": 1.0 + i, "bad3": 0.1} for i, r in
            enumerate(("default", "constant", *zero_shot.REPRESENTATIONS))}  # fmt: skip
    result = {
        "script": "cmd",
        "seconds": 2.0,
        "splits": {"a": {"frames": 3, "rows": rows}, "b": {"frames": 4, "rows": rows}},
        "verdict": "no",
    }
    text = zero_shot.page(result)
    assert "| left \\| right | a (3) | b (4) |" in text
    assert "| `default` | 1.000 (10.0) | 1.000 (10.0) |" in text
    assert "| gray \\| recon | 3.000 (10.0) | 3.000 (10.0) |" in text
    assert text.rstrip().endswith("Adopted: no")
