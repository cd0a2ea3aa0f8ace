"""Every shipped stereo model loads, predicts at any size, and its card says how it was chosen:
its benchmark figures are the Table 1 row it names (docs/results/table1.json), or its
``shipped`` block names the validation split that chose it and the test figures read once."""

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


def _check_choice(name: str, card: dict, max_disp_px: float) -> None:
    """The card says which validation split chose the model, and its test figures are the
    row it names (a Table 1 row) or the ones its shipping script read once."""
    if "shipped" in card:
        shipped = card["shipped"]
        assert shipped["name"] == name
        assert "validation" in shipped["chosen_on"] and "test" not in shipped["chosen_on"]
        assert (ROOT / shipped["config"]).is_file()
        assert shipped["test"]["n_frames"] > 0
        assert 0 < shipped["test"]["epe"] < max_disp_px
        assert shipped["script"].startswith("uv run python scripts/ship_model.py")
        return
    benchmark = card["metrics"]["benchmark"]
    row = card["table1_row"]
    assert benchmark["table1_row"] == row["name"]
    assert (ROOT / row["config"]).is_file()
    rows = {r["name"]: r for r in json.loads(TABLE1.read_text(encoding="utf-8"))["rows"]}
    assert math.isclose(rows[row["name"]]["epe"], benchmark["epe"], rel_tol=1e-9)


@pytest.mark.parametrize("name", shipped_stereo_names())
def test_a_shipped_model_predicts_and_says_how_it_was_chosen(name, rng):
    pipe = StereoPipeline.load(name)
    card = pipe.card
    _check_choice(name, card, pipe.max_disp_px)
    height, width = 40, 56
    left = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    if pipe.inputs.right == "gray":  # an intensity-intensity net: labels in pre-training only
        assert card["mode"] == "supervised"
        d_left, d_right = pipe.predict(left, rng.random((height, width)).astype(np.float32))
    else:
        assert card["mode"] == "self_supervised", "a shipped event model never read ground truth"
        events = random_events(rng, 3000, height, width, span_us=400_000)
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
