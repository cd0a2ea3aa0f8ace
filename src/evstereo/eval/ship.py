"""Shipping a run's weights with a model card that says how it was chosen.

:func:`ship_run` evaluates a finished stereo run on the validation set (the split that chose
it) and reads the test set once, then exports its weights (:func:`evstereo.stereo.weights.
export_weights`) and writes both into the card: ``selection`` (split ``validation``, its
folder and figures) and ``metrics.benchmark`` (split ``test``, read after the choice). The
choice itself (which row and seed) is made on validation figures, e.g. the shipping candidate
of ``docs/results/table1.md``; this function never compares runs.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from evstereo.errors import ConfigError
from evstereo.eval.stereo_eval import evaluate_stereo
from evstereo.fileio import write_text_atomic
from evstereo.pipeline import StereoPipeline
from evstereo.stereo.weights import WEIGHTS_NAME, card_path, export_weights, read_card

FIGURES = ("epe", "bad1", "bad3", "bad5", "n_frames")


def _figures(result: Mapping[str, Any]) -> dict[str, Any]:
    return {k: result[k] for k in FIGURES}


def ship_run(
    run: str | Path,
    name: str,
    *,
    dest: str | Path,
    val_dir: str | Path,
    test_dir: str | Path,
    command: str | None = None,
    device: str = "cpu",
) -> Path:
    """Export ``run`` as ``dest/<name>.safetensors`` with its validation and test figures.

    Args:
        run: a finished run folder (``model.safetensors`` + ``model.json``) of a
            never-ground-truth (self-supervised) run, or of an intensity-intensity
            pre-training (right input ``gray``, supervised on synthetic labels).
        name: the exported stem, e.g. ``"stereo-default"``.
        dest: the weights folder (``src/evstereo/weights`` to ship).
        val_dir: the validation set (a folder written by ``evstereo simulate``) that chose it.
        test_dir: the test set, read once for the card's benchmark figures.
        command: the command line to record in the card.
        device: where the evaluation runs.

    Returns:
        The exported ``.safetensors`` path; its card beside it.

    Raises:
        ConfigError: an event run trained with ground truth (``mode: supervised``), or the
            validation and test sets are the same folder.
        WeightsError: the run has no final weights.
        FormatError: a data folder is not a synthetic data set.
    """
    run = Path(run)
    if Path(val_dir).resolve() == Path(test_dir).resolve():
        raise ConfigError(f"the validation and the test set are the same folder ({val_dir})")
    card = read_card(run / WEIGHTS_NAME)
    intensity = (card.get("data") or {}).get("right_input") == "gray"
    if card.get("mode") == "supervised" and not intensity:
        raise ConfigError(
            f"{run} was trained with ground truth (mode 'supervised'); ship a self-supervised "
            "run (only an intensity-intensity pre-training, right input gray, ships supervised)"
        )
    pipe = StereoPipeline.load(run, device=device)
    val = evaluate_stereo(pipe, val_dir, device=device)
    test = evaluate_stereo(pipe, test_dir, device=device)
    target = export_weights(run, dest, name)
    card = json.loads(card_path(target).read_text(encoding="utf-8"))
    trained = (card.get("train_config") or {}).get("data") or {}
    card.setdefault("data", {}).setdefault("recon_history", trained.get("recon_history", 0))
    row = (card.get("train_config") or {}).get("row")
    card["selection"] = {
        "split": "validation",
        "data_dir": str(val_dir),
        **_figures(val),
        "note": "the row and seed were chosen on validation figures; the test set chose nothing",
    }
    card.setdefault("metrics", {})["benchmark"] = {
        "split": "test",
        "data_dir": str(test_dir),
        **_figures(test),
        "note": "read once, after the choice",
    }
    config = (card.get("train_config") or {}).get("name")
    card["shipped"] = {
        "run": str(run),
        "seed": card.get("seed"),
        "command": command,
        "train_command": card.get("command"),
        "config_name": config,
    }
    if row is not None:
        card["table1_row"] = {k: row.get(k) for k in ("label", "paper_row", "recon", "network")}
    write_text_atomic(card_path(target), json.dumps(card, indent=2) + "\n")
    return target
