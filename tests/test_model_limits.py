"""Tests of model limits: the range and trained size said in the open, saturation warned."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.model_limits import ModelLimits, saturated_fraction, saturation_warning


def test_limits_from_a_card() -> None:
    card = {"data": {"crop": [96, 128], "train_dir": "data/x"}}
    limits = ModelLimits.from_card(card, 48)
    assert limits == ModelLimits(48.0, (96, 128), "data/x")
    assert limits.describe() == "disparity range 0-48 px, trained on 96x128 crops (data/x)"
    assert ModelLimits.from_card({"trained_size": [10, 20], "data": {}}, 32).trained_size == (
        10,
        20,
    )
    assert ModelLimits.from_card({}, 32).describe() == "disparity range 0-32 px"


def test_saturation() -> None:
    d = np.zeros((10, 10), np.float32)
    d[0, :2] = 47.2  # 2 % within 1 px of 48: not more than 2 %
    assert saturated_fraction(d, 48) == pytest.approx(0.02)
    assert saturation_warning(d, 48) is None
    d[0, 2] = 48.0
    message = saturation_warning(d, 48)
    assert message is not None and "3.0%" in message and "48 px" in message
    assert saturated_fraction(np.full((2, 2), np.nan), 48) == 0.0
    d[5, 5] = np.nan  # NaN pixels are not counted
    assert saturated_fraction(d, 48) == pytest.approx(3 / 99)
