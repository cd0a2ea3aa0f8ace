"""scripts/results_streaming.py: its rule and its page."""

from __future__ import annotations


def figures(per_frame: float, stream: float) -> dict:
    row = {"bad1": 0.5, "bad3": 0.2}
    return {
        "frames": 3,
        "per_frame": {**row, "epe": per_frame, "right_input_s_per_frame": 0.3},
        "stream": {**row, "epe": stream, "right_input_s_per_frame": 0.1},
        "constant": {**row, "epe": 9.0},
        "steps_per_frame": {"per_frame": 6, "stream": 1.5},
    }


def test_the_rule_streams_only_within_five_percent(load_script):
    streaming = load_script("results_streaming")
    assert streaming.decide(figures(2.0, 2.1))[0] is True
    stream, text = streaming.decide(figures(2.0, 2.12))
    assert stream is False and "1.060 (above 1.05): per-frame by default" in text


def test_the_page_has_a_row_per_way_and_the_choice(load_script):
    streaming = load_script("results_streaming")
    result = {
        "script": "cmd",
        "machine": "m",
        "seconds": 1.0,
        "models": {"default": {"validation": figures(2.0, 2.2), "test": figures(3.0, 3.1)}},
        "decisions": {"default": "the choice"},
    }
    text = streaming.page(result)
    assert "| `default` | validation | 3 | stream | 2.200 | 50.0 | 20.0 | 1.50 | 100 |" in text
    assert "| `default` | test | 3 | constant | 9.000 | 50.0 | 20.0 | - | - |" in text
    assert "- `default`: the choice" in text


def test_a_model_may_name_its_precision(load_script):
    streaming = load_script("results_streaming")
    assert streaming.model_spec("default") == ("default", "float32")
    assert streaming.model_spec("default@bfloat16") == ("default", "bfloat16")
