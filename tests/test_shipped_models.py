"""Every shipped stereo model loads, predicts at any size, its card says which split chose it,
and its benchmark figures are those of its Table 1 run where docs/results/table1.json holds it."""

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


def table1_seed(label, seed, sha256):
    """The test figures docs/results/table1.json holds for seed ``seed`` of the row ``label``
    when that seed's weights are the shipped ones (``sha256``); None for another run of the
    same config (a model shipped from an earlier run of its row) or a row the table lacks."""
    payload = json.loads(TABLE1.read_text(encoding="utf-8"))
    for row in [*payload["rows"], *payload.get("sweep", [])]:
        if row.get("label") == label:
            for s in row.get("per_seed", []):
                if s["seed"] == seed and s.get("weights_sha256") == sha256:
                    return s
    return None


@pytest.mark.parametrize("name", shipped_stereo_names())
def test_a_shipped_model_predicts_and_says_which_split_chose_it(name, rng):
    pipe = StereoPipeline.load(name)
    card = pipe.card
    benchmark = card["metrics"]["benchmark"]
    if pipe.inputs.right == "gray":  # an intensity-intensity net: labels in pre-training only
        assert card["mode"] == "supervised"
    else:
        assert card["mode"] == "self_supervised", "a shipped event model never read ground truth"
    selection = card["selection"]
    if selection["split"] == "validation":  # shipped by `evstereo export`
        assert benchmark["split"] == "test" and benchmark["data_dir"] != selection["data_dir"]
        label = (card.get("table1_row") or {}).get("label")  # None: a run outside Table 1
    else:  # shipped before the validation split existed: the card says so
        assert selection["split"] == "test" and "before the validation split" in selection["note"]
        label = card["table1_row"]["name"]
        assert (ROOT / card["table1_row"]["config"]).is_file()
    measured = None if label is None else table1_seed(label, card["seed"], card["sha256"])
    if measured is not None:  # the table holds that run: the same figures, up to the float32
        # sums of another thread count
        assert math.isclose(measured["epe"], benchmark["epe"], rel_tol=1e-6)
        if selection["split"] == "validation":
            assert math.isclose(measured["val"]["epe"], selection["epe"], rel_tol=1e-6)
    height, width = 40, 56
    left = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    if pipe.inputs.right == "gray":
        d_left, d_right = pipe.predict(left, rng.random((height, width)).astype(np.float32))
    else:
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
