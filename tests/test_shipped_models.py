"""Every shipped stereo model loads, predicts at any size, and its card's benchmark figures are
the Table 1 row it names (docs/results/table1.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from evstereo.pipeline import StereoPipeline, shipped_stereo_names
from evstereo.testing import random_events

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = ROOT / "docs" / "results" / "table1.json"

pytestmark = pytest.mark.usefixtures("one_thread")


def test_the_default_model_ships():
    names = shipped_stereo_names()
    assert "default" in names
    assert not [n for n in names if "." in n], "a model's own reconstructor is not a model"


@pytest.mark.parametrize("name", shipped_stereo_names())
def test_a_shipped_model_predicts_and_matches_its_table_row(name, rng):
    pipe = StereoPipeline.load(name)
    card = pipe.card
    benchmark = card["metrics"]["benchmark"]
    row = card["table1_row"]
    assert benchmark["table1_row"] == row["name"]
    assert (ROOT / row["config"]).is_file()
    assert card["mode"] == "self_supervised", "a shipped model never read ground truth"
    rows = {r["name"]: r for r in json.loads(TABLE1.read_text(encoding="utf-8"))["rows"]}
    assert math.isclose(rows[row["name"]]["epe"], benchmark["epe"], rel_tol=1e-9)
    height, width = 40, 56
    events = random_events(rng, 3000, height, width, span_us=400_000)
    left = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    d_left, d_right = pipe.predict(left, events)
    assert d_left.shape == d_right.shape == (height, width)
    assert np.isfinite(d_left).all() and d_left.min() >= 0
    assert d_left.max() <= pipe.max_disp_px
    own = card["data"].get("recon_weights")
    if own is not None:  # a reconstructor fine-tuned with the net ships beside it
        from evstereo.modelcard import read_tensors

        assert own == f"stereo-{name}.recon.safetensors"
        tensors, _ = read_tensors(ROOT / "src" / "evstereo" / "weights" / own)
        state = pipe.reconstructor.net.state_dict()
        assert state.keys() == tensors.keys()
        assert all(np.array_equal(state[k].numpy(), tensors[k].numpy()) for k in tensors)
