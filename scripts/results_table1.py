"""Collect the Table 1 ablation (CPU scale) and write docs/results/table1.json, table1.md and the
convergence curves under docs/images/table1/.

    uv run python scripts/results_table1.py [--runs runs/table1] \
        [--data data/synth-target-test] [--refresh]

For every row config present under configs/table1/ (one YAML per row, see ROWS) it finds the run
folder ``<runs>/<stem>``, evaluates the run's final weights on the test set with
:func:`evstereo.eval.stereo_eval.evaluate_stereo` (cached beside the weights in
``eval-table1.json``, keyed by the weights' SHA-256; ``--refresh`` re-evaluates), measures the
predicted disparity range against the ground truth's, and reads the training time from the run's
``metrics.jsonl``. Baseline rows (no training) evaluate the pre-trained weights with the row's
reconstruction as the right input. A row whose run is missing or unfinished is listed as
"not run" with the reason; no figure is ever filled in by hand. A pass that would turn rows the
written tables hold figures for into "not run" (their run folders are not on this machine)
writes nothing and exits 1, unless ``--allow-missing`` is given. The ``sgbm`` row comes from
docs/results/sgbm.json (voxel input); the paper's figures are a separate reference table.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from evstereo.fileio import atomic_path, write_text_atomic  # noqa: E402

CONFIG_DIR = ROOT / "configs" / "table1"
JSON_OUT = ROOT / "docs" / "results" / "table1.json"
MD_OUT = ROOT / "docs" / "results" / "table1.md"
IMAGES = ROOT / "docs" / "images" / "table1"
SGBM_JSON = ROOT / "docs" / "results" / "sgbm.json"
RECIPE = ROOT / "docs" / "recipe.md"
BEGIN, END = "<!-- table1:begin -->", "<!-- table1:end -->"
EVAL_CACHE = "eval-table1.json"
DIAG_FRAMES = 40


@dataclass(frozen=True)
class Row:
    """One row of the ablation: its config stem and what it is."""

    stem: str
    name: str
    recon: str
    features: str
    losses: str
    kind: str  # "train" (a run folder) or "baseline" (pre-trained weights, no training)
    about: str
    needs_recon: str | None = None  # shipped reconstruction weights the row needs
    net: str = "aanet"  # the stereo net: "aanet" or "deeppruner"


_CORE: tuple[Row, ...] = (
    Row(
        "baseline",
        "baseline",
        "firenet",
        "shared",
        "none (pre-trained only)",
        "baseline",
        "FireNet reconstruction + pre-trained intensity-intensity AANet, no fine-tuning",
        "firenet",
    ),
    Row(
        "baseline-e2vid",
        "baseline (E2VID)",
        "e2vid",
        "shared",
        "none (pre-trained only)",
        "baseline",
        "E2VID reconstruction + pre-trained intensity-intensity AANet, no fine-tuning",
        "e2vid",
    ),
    Row(
        "baseline-filter",
        "baseline-filter",
        "filter",
        "shared",
        "none (pre-trained only)",
        "baseline",
        "extra: non-learned filter reconstruction + pre-trained AANet, no fine-tuning",
    ),
    Row(
        "gd+sm-star",
        "gd+sm*",
        "firenet",
        "modality_specific",
        "gd+sm",
        "train",
        "FireNet + AANet, self-supervised L_gd + L_sm, features split per modality",
        "firenet",
    ),
    Row(
        "all",
        "all",
        "firenet",
        "shared",
        "gd+sm+cc+itn",
        "train",
        "FireNet + AANet, all four losses, shared features",
        "firenet",
    ),
    Row(
        "all-star",
        "all*",
        "firenet",
        "modality_specific",
        "gd+sm+cc+itn",
        "train",
        "FireNet + AANet, all four losses, features per modality (warm start from gd+sm*)",
        "firenet",
    ),
    Row(
        "gd+sm-star-1scale",
        "gd+sm* (L_gd 1 scale)",
        "firenet",
        "modality_specific",
        "gd+sm",
        "train",
        "recipe ablation: as gd+sm* with L_gd at the paper's single scale",
        "firenet",
    ),
    Row(
        "all-star-noramp",
        "all* (no ramp)",
        "firenet",
        "modality_specific",
        "gd+sm+cc+itn",
        "train",
        "recipe ablation: all four losses at the paper's weights from step 0, straight from the "
        "pre-trained net (no warm-up, no ramp)",
        "firenet",
    ),
    Row(
        "gd+sm-star-e2vid",
        "gd+sm* (E2VID)",
        "e2vid",
        "modality_specific",
        "gd+sm",
        "train",
        "E2VID + AANet, self-supervised L_gd + L_sm, features split per modality",
        "e2vid",
    ),
    Row(
        "all-star-e2vid",
        "all* (E2VID)",
        "e2vid",
        "modality_specific",
        "gd+sm+cc+itn",
        "train",
        "E2VID + AANet, all four losses, features per modality (warm start from gd+sm* (E2VID))",
        "e2vid",
    ),
    Row(
        "dp-baseline",
        "baseline (DeepPruner)",
        "firenet",
        "shared",
        "none (pre-trained only)",
        "baseline",
        "FireNet reconstruction + pre-trained intensity-intensity DeepPruner, no fine-tuning",
        "firenet",
        net="deeppruner",
    ),
    Row(
        "dp-gd+sm-star",
        "gd+sm* (DeepPruner)",
        "firenet",
        "modality_specific",
        "gd+sm",
        "train",
        "FireNet + DeepPruner, self-supervised L_gd + L_sm, features split per modality",
        "firenet",
        net="deeppruner",
    ),
    Row(
        "dp-all-star",
        "all* (DeepPruner)",
        "firenet",
        "modality_specific",
        "gd+sm+cc+itn",
        "train",
        "FireNet + DeepPruner, all four losses, features per modality (warm start from "
        "gd+sm* (DeepPruner))",
        "firenet",
        net="deeppruner",
    ),
    Row(
        "voxel-gd+sm-star",
        "voxel-gd+sm*",
        "none",
        "modality_specific",
        "gd+sm",
        "train",
        "voxel grid fed directly + AANet, L_gd + L_sm, features per modality",
    ),
    Row(
        "voxel-star",
        "voxel*",
        "none",
        "modality_specific",
        "gd+sm+cc+itn",
        "train",
        "voxel grid fed directly + AANet, all four losses (warm start from voxel-gd+sm*)",
    ),
    Row(
        "all-star-long",
        "all* (longer)",
        "firenet",
        "modality_specific",
        "gd+sm+cc+itn",
        "train",
        "recipe: all* continued for 750 more steps on the full target train set (30 sequences), "
        "cosine lr decay",
        "firenet",
    ),
    Row(
        "voxel-star-long",
        "voxel* (longer)",
        "none",
        "modality_specific",
        "gd+sm+cc+itn",
        "train",
        "recipe: voxel* continued for 750 more steps on the full target train set (30 "
        "sequences), cosine lr decay",
    ),
    Row(
        "voxel-gd+sm-star-w20",
        "voxel-gd+sm* (20 ms window)",
        "none",
        "modality_specific",
        "gd+sm",
        "train",
        "recipe: voxel-gd+sm* with a 20 ms event window instead of 50 ms (less motion smear, "
        "fewer events)",
    ),
    Row(
        "voxel-star-w20",
        "voxel* (20 ms window)",
        "none",
        "modality_specific",
        "gd+sm+cc+itn",
        "train",
        "recipe: voxel* with a 20 ms event window (warm start from voxel-gd+sm* (20 ms window))",
    ),
)

_BOUNDS: tuple[Row, ...] = (
    Row(
        "upper",
        "upper",
        "none",
        "shared",
        "supervised (ground truth)",
        "train",
        "upper bound: gray-gray input, fine-tuned with ground truth on the target train split",
    ),
    Row(
        "upper-voxel",
        "upper (voxel input)",
        "none",
        "modality_specific",
        "supervised (ground truth)",
        "train",
        "diagnostic: the voxel grid fed directly, fine-tuned with ground truth on the target train "
        "split (what the event input allows; voxel* is the same input without ground truth)",
    ),
    Row(
        "upper-voxel-long",
        "upper (voxel input, longer)",
        "none",
        "modality_specific",
        "supervised (ground truth)",
        "train",
        "diagnostic: upper (voxel input) for 1500 steps instead of 500",
    ),
    Row(
        "upper-voxel-pf",
        "upper (voxel input, full pretrain)",
        "none",
        "modality_specific",
        "supervised (ground truth)",
        "train",
        "diagnostic: upper (voxel input) fine-tuned from `pretrain (full, longer)`, the "
        "pre-training of the shipped model",
    ),
    Row(
        "upper-voxel-pf-wide",
        "upper (voxel input, full pretrain, wide)",
        "none",
        "modality_specific",
        "supervised (ground truth)",
        "train",
        "diagnostic: upper (voxel input, full pretrain) with the wider net of "
        "`pretrain (full, longer, wide)`: does capacity move the event-input bound?",
    ),
    Row(
        "upper-voxel-b10",
        "upper (voxel input, 10 bins)",
        "none",
        "modality_specific",
        "supervised (ground truth)",
        "train",
        "diagnostic: upper (voxel input) with a 10-bin voxel grid instead of 5",
    ),
    Row(
        "pretrain",
        "pretrain",
        "none",
        "shared",
        "supervised (ground truth, pretrain set)",
        "train",
        "extra: the pre-trained net itself on gray-gray input (stage 1, no target data)",
    ),
    Row(
        "pretrain-full",
        "pretrain (full, longer)",
        "none",
        "shared",
        "supervised (ground truth, pretrain set)",
        "train",
        "extra: pre-training on all 40 synth-pretrain sequences for 3000 steps (twice the "
        "steps of `pretrain`, on its 15-sequence subset)",
    ),
    Row(
        "pretrain-full-wide",
        "pretrain (full, longer, wide)",
        "none",
        "shared",
        "supervised (ground truth, pretrain set)",
        "train",
        "extra: `pretrain (full, longer)` with a wider net (stem 24, widths 32/48/64, features "
        "48, two residual blocks)",
    ),
    Row(
        "dp-pretrain",
        "pretrain (DeepPruner)",
        "none",
        "shared",
        "supervised (ground truth, pretrain set)",
        "train",
        "extra: the pre-trained DeepPruner on gray-gray input (stage 1, no target data)",
        net="deeppruner",
    ),
)

_BASELINE_FULL_PRETRAIN = Row(
    "baseline-pf",
    "baseline (full pretrain)",
    "firenet",
    "shared",
    "none (pre-trained only)",
    "baseline",
    "FireNet reconstruction + the `pretrain (full, longer)` net, no fine-tuning",
    "firenet",
)


def _variant(base: Row, suffix: str, label: str, about: str) -> Row:
    """``base`` rerun with one change: stem ``<stem>-<suffix>``, name ``<name> (<label>)`` (or
    ``<name>, <label>)`` inside an existing parenthesis)."""
    name = f"{base.name[:-1]}, {label})" if base.name.endswith(")") else f"{base.name} ({label})"
    return dataclasses.replace(base, stem=f"{base.stem}-{suffix}", name=name, about=about)


def _chains(
    rows: tuple[Row, ...], suffix: str, label: str, what: str, *, of: str = ""
) -> tuple[Row, ...]:
    """The fine-tuning chains among ``rows`` whose stems end in ``of`` (the L_gd + L_sm warm-up,
    then all four losses from it; FireNet, then voxel), rerun with one change that ``what``
    describes."""
    by_stem = {row.stem: row for row in rows}
    out: list[Row] = []
    for first, second in (("gd+sm-star", "all-star"), ("voxel-gd+sm-star", "voxel-star")):
        warm, full = by_stem[first + of], by_stem[second + of]
        warm_up = _variant(warm, suffix, label, f"{warm.name} {what}")
        out += [warm_up, _variant(full, suffix, label, f"{full.name} from {warm_up.name}")]
    return tuple(out)


_FULL_PRETRAIN = _chains(
    _CORE, "pf", "full pretrain", "from `pretrain (full, longer)` instead of `pretrain`"
)

_LONGER_FULL_PRETRAIN = _variant(
    next(row for row in _CORE if row.stem == "all-star-long"),
    "pf",
    "full pretrain",
    "recipe: all* (full pretrain) continued for 750 more steps on the full target train set "
    "(30 sequences), cosine lr decay",
)

_HISTORY_LABEL = "5-window history"
_HISTORY_WHAT = (
    "with the FireNet reconstruction run recurrently over the 5 windows of 50 ms before each "
    "frame's own (`data.recon_history: 5`) instead of from a fresh state on one window"
)
_HISTORY = (
    _variant(
        _BASELINE_FULL_PRETRAIN,
        "h5",
        _HISTORY_LABEL,
        f"{_BASELINE_FULL_PRETRAIN.name} {_HISTORY_WHAT}",
    ),
    *_chains(_FULL_PRETRAIN, "h5", _HISTORY_LABEL, _HISTORY_WHAT, of="-pf")[:2],
)
_E2VID_HISTORY = (
    dataclasses.replace(
        _HISTORY[1],
        stem="gd+sm-star-e2vid-pf-h5",
        name="gd+sm* (E2VID, full pretrain, 5-window history)",
        recon="e2vid",
        needs_recon="e2vid",
        about="gd+sm* (E2VID) from `pretrain (full, longer)`, "
        + _HISTORY_WHAT.replace("FireNet", "E2VID"),
    ),
    dataclasses.replace(
        _HISTORY[2],
        stem="all-star-e2vid-pf-h5",
        name="all* (E2VID, full pretrain, 5-window history)",
        recon="e2vid",
        needs_recon="e2vid",
        about="all* (E2VID) from gd+sm* (E2VID, full pretrain, 5-window history)",
    ),
)
_HISTORY_NO_WARM_UP = dataclasses.replace(
    _HISTORY[2],
    stem="all-star-pf-h5-nowarm",
    name="all* (full pretrain, 5-window history, no warm-up)",
    about="recipe ablation: all* (full pretrain, 5-window history) straight from `pretrain "
    "(full, longer)` (features split there), without the L_gd + L_sm warm-up; L_cc and L_itn "
    "ramped in over 100 steps as in the recipe",
)
_HISTORY_SHARED = dataclasses.replace(
    _HISTORY[2],
    stem="all-pf-h5",
    name="all (full pretrain, 5-window history)",
    features="shared",
    about="all (shared features) from `pretrain (full, longer)`, " + _HISTORY_WHAT,
)
_UPPER_RECON_HISTORY = Row(
    "upper-recon-pf-h5",
    "upper (FireNet input, full pretrain, 5-window history)",
    "firenet",
    "modality_specific",
    "supervised (ground truth)",
    "train",
    "diagnostic: the FireNet reconstruction after 5 earlier windows, fine-tuned with ground "
    "truth from `pretrain (full, longer)` (what that input allows; all* (full pretrain, "
    "5-window history) is the same input without ground truth)",
    "firenet",
)
_UPPER_E2VID_HISTORY = dataclasses.replace(
    _UPPER_RECON_HISTORY,
    stem="upper-recon-e2vid-pf-h5",
    name="upper (E2VID input, full pretrain, 5-window history)",
    recon="e2vid",
    needs_recon="e2vid",
    about=_UPPER_RECON_HISTORY.about.replace("FireNet", "E2VID").replace(
        "all* (full pretrain,", "all* (E2VID, full pretrain,"
    ),
)
_HISTORY_WIDE = tuple(
    _variant(row, "wide", "wide", f"{row.name} from `pretrain (full, longer, wide)` (a wider net)")
    for row in (_HISTORY[1], _HISTORY[2], _UPPER_RECON_HISTORY)
)
_HISTORY_RETUNED = (
    _variant(
        _HISTORY[1],
        "s200",
        "200 steps",
        f"{_HISTORY[1].name} for 200 steps instead of 500 (a shorter warm-up)",
    ),
    _variant(
        _HISTORY[2],
        "s200",
        "200-step warm-up",
        f"{_HISTORY[2].name} from gd+sm* (full pretrain, 5-window history, 200 steps)",
    ),
    _variant(
        _HISTORY[2],
        "x2w",
        "2x L_cc, L_itn",
        f"{_HISTORY[2].name} with twice the paper's weights of L_cc and L_itn (0.05, 0.01)",
    ),
)
_HISTORY_JOINT = (
    _variant(
        _HISTORY[2],
        "cont",
        "250 more steps",
        f"recipe control: {_HISTORY[2].name} continued for 250 more steps, FireNet frozen",
    ),
    _variant(
        _HISTORY[2],
        "joint",
        "FireNet fine-tuned",
        f"recipe: {_HISTORY[2].name} continued for 250 more steps with FireNet fine-tuned "
        "together with the net through the four losses (`data.recon_trainable`, FireNet's lr "
        "that of the net)",
    ),
    _variant(
        _HISTORY[2],
        "joint-all",
        "FireNet fine-tuned throughout",
        f"recipe: {_HISTORY[2].name} with FireNet fine-tuned together with the net from its "
        "first step (`data.recon_trainable`, FireNet's lr that of the net)",
    ),
    _variant(
        _HISTORY[2],
        "joint-all-lr5",
        "FireNet fine-tuned throughout, its lr 5e-4",
        f"recipe: {_HISTORY[2].name} with FireNet fine-tuned together with the net from its "
        "first step at 5x the net's lr (`optimizer.recon_lr: 5e-4`)",
    ),
)
_FL_LABEL = "FireNet longer"
_FL_WHAT = (
    "with FireNet trained about 8x longer (`configs/recon/train-firenet-long.yaml`, "
    "`data.recon_weights`) instead of the shipped one"
)
_HISTORY_FIRENET_LONG = (
    *(
        _variant(row, "fl", _FL_LABEL, f"{row.name} {_FL_WHAT}")
        for row in (_HISTORY[0], _HISTORY[1])
    ),
    _variant(
        _HISTORY[2],
        "fl",
        _FL_LABEL,
        f"{_HISTORY[2].name} {_FL_WHAT}, from gd+sm* (full pretrain, 5-window history, "
        "FireNet longer)",
    ),
)
_JOINT_FIRENET_LONG = _variant(
    _HISTORY_FIRENET_LONG[2],
    "joint-all",
    "fine-tuned throughout",
    f"recipe: {_HISTORY_FIRENET_LONG[2].name} with that FireNet fine-tuned together with the "
    "net from its first step (`data.recon_trainable`, FireNet's lr that of the net)",
)
_UPPER_FIRENET_LONG = _variant(
    _UPPER_RECON_HISTORY, "fl", _FL_LABEL, f"diagnostic: {_UPPER_RECON_HISTORY.name} {_FL_WHAT}"
)
_UPPER_JOINT_FIRENET_LONG = _variant(
    _UPPER_FIRENET_LONG,
    "joint",
    "fine-tuned",
    f"diagnostic: {_UPPER_FIRENET_LONG.name} with that FireNet fine-tuned together with the net "
    "(`data.recon_trainable`, FireNet's lr 1e-4): what the event input allows when the front "
    "end may adapt too",
)
_CORE_BY_STEM = {row.stem: row for row in _CORE}
_DEEPPRUNER_HISTORY = tuple(
    _variant(
        _CORE_BY_STEM[stem],
        "h5",
        _HISTORY_LABEL,
        f"{_CORE_BY_STEM[stem].name} {_HISTORY_WHAT}"
        if stem != "dp-all-star"
        else f"{_CORE_BY_STEM[stem].name} from gd+sm* (DeepPruner, 5-window history)",
    )
    for stem in ("dp-baseline", "dp-gd+sm-star", "dp-all-star")
)
_LONGER_HISTORY_BASELINES = tuple(
    dataclasses.replace(
        _HISTORY[0],
        stem=f"baseline-pf-h{k}",
        name=f"baseline (full pretrain, {k}-window history)",
        about=f"{_BASELINE_FULL_PRETRAIN.name} "
        + _HISTORY_WHAT.replace("5 windows", f"{k} windows").replace(": 5", f": {k}"),
    )
    for k in (10, 20)
)
_HISTORY_SEED1 = tuple(
    _variant(row, "seed1", "seed 1", f"{row.name} with seed 1") for row in _HISTORY[1:]
)
_E2VID_HISTORY_SEED1 = tuple(
    _variant(row, "seed1", "seed 1", f"{row.name} with seed 1") for row in _E2VID_HISTORY
)

_VOXEL_FULL_PRETRAIN = {row.stem: row for row in _FULL_PRETRAIN}
_TEN_BINS = (
    _variant(
        _VOXEL_FULL_PRETRAIN["voxel-gd+sm-star-pf"],
        "b10",
        "10 bins",
        "voxel-gd+sm* (full pretrain) with a 10-bin voxel grid instead of 5",
    ),
    _variant(
        _VOXEL_FULL_PRETRAIN["voxel-star-pf"],
        "b10",
        "10 bins",
        "voxel* (full pretrain) with a 10-bin voxel grid, from voxel-gd+sm* (full pretrain, 10 bins)",
    ),
)

_WIDE = tuple(
    _variant(
        row,
        "wide",
        "wide",
        f"{row.name} from `pretrain (full, longer, wide)` (a wider net), from its own wide warm-up"
        if row.stem.startswith("voxel-star")
        else f"{row.name} from `pretrain (full, longer, wide)` (a wider net)",
    )
    for row in (*(r for r in _FULL_PRETRAIN if r.stem.startswith("voxel")), *_TEN_BINS)
)

_WIDE_VOXEL_STAR = next(row for row in _WIDE if row.stem == "voxel-star-pf-wide")
_WIDE_RETUNED = (
    _variant(_WIDE_VOXEL_STAR, "lr5", "lr 5e-5", f"{_WIDE_VOXEL_STAR.name} with half the lr"),
    _variant(
        _WIDE_VOXEL_STAR,
        "half",
        "half L_cc, L_itn",
        f"{_WIDE_VOXEL_STAR.name} with half the weights of L_cc and L_itn",
    ),
    _variant(_WIDE_VOXEL_STAR, "x2", "500 steps", f"{_WIDE_VOXEL_STAR.name} for 500 steps"),
    _variant(
        _WIDE_VOXEL_STAR,
        "ramp",
        "500 steps, 300-step ramp",
        f"{_WIDE_VOXEL_STAR.name} for 500 steps, L_cc and L_itn ramped in over 300",
    ),
)

ROWS: tuple[Row, ...] = (
    *_CORE,
    *_chains(_CORE, "seed1", "seed 1", "with seed 1"),
    _BASELINE_FULL_PRETRAIN,
    *_FULL_PRETRAIN,
    _LONGER_FULL_PRETRAIN,
    *_TEN_BINS,
    *(_variant(row, "seed1", "seed 1", f"{row.name} with seed 1") for row in _TEN_BINS),
    *_WIDE,
    *_WIDE_RETUNED,
    *_chains(_FULL_PRETRAIN, "seed1", "seed 1", "with seed 1", of="-pf"),
    *_HISTORY,
    *_LONGER_HISTORY_BASELINES,
    *_HISTORY_SEED1,
    *_E2VID_HISTORY,
    *_E2VID_HISTORY_SEED1,
    _HISTORY_NO_WARM_UP,
    *_HISTORY_RETUNED,
    _HISTORY_SHARED,
    *_HISTORY_WIDE[:2],
    *_HISTORY_JOINT,
    *_HISTORY_FIRENET_LONG,
    _JOINT_FIRENET_LONG,
    *(
        _variant(row, "seed1", "seed 1", f"{row.name} with seed 1")
        for row in (_HISTORY_FIRENET_LONG[1], _HISTORY_FIRENET_LONG[2], _JOINT_FIRENET_LONG)
    ),
    *_DEEPPRUNER_HISTORY,
    *(row for row in _BOUNDS if row.stem.startswith("upper")),
    _UPPER_RECON_HISTORY,
    _UPPER_FIRENET_LONG,
    _UPPER_JOINT_FIRENET_LONG,
    _HISTORY_WIDE[2],
    _UPPER_E2VID_HISTORY,
    *(row for row in _BOUNDS if not row.stem.startswith("upper")),
)
"""Every row, in the table's order; the seed-1 and full-pretrain rows derive from their bases."""

NET_NAMES = {"aanet": "AANet", "deeppruner": "DeepPruner"}

# The paper's Table 1 (synthetic; EPE / >1 / >3 / >5), a reference only (Gu, Zhou, Chu et al.).
PAPER = (
    ("upper bound (DeepPruner, both views intensity)", "0.712 / 0.123 / 0.027 / 0.015"),
    ("baselines (reconstruction + pre-trained stereo)", "EPE 4.8-10.3"),
    ("L_gd + L_sm, per-modality features", "EPE 1.32-1.59"),
    ("all losses, shared features", "EPE 1.57-1.99"),
    ("all losses, per-modality: FireNet + AANet", "EPE 1.201"),
    ("all losses, per-modality: E2VID + AANet", "EPE 1.101"),
    ("all losses, per-modality: FireNet + DeepPruner", "EPE 0.971"),
    ("all losses, per-modality: E2VID + DeepPruner", "0.913 / 0.289 / 0.074 / 0.042"),
    ("Monodepth2", "EPE 8.849"),
)


# -- helpers ---------------------------------------------------------------------------------------
def sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_metrics(run_dir: Path) -> list[dict[str, Any]]:
    """The JSON lines of ``run_dir/metrics.jsonl`` (empty when absent)."""
    path = run_dir / "metrics.jsonl"
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line]


def train_minutes(lines: list[dict[str, Any]]) -> float | None:
    """Wall minutes of a run: the sum of the train lines' ``seconds`` (evaluations included)."""
    seconds = [float(x["seconds"]) for x in lines if x.get("kind") == "train" and "seconds" in x]
    return round(sum(seconds) / 60.0, 2) if seconds else None


def finite(x: Any) -> float | None:
    """``x`` as a float, None when missing or not finite."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def train_command(stem: str, runs: Path) -> str:
    """The command line that trains row ``stem``."""
    return shlex.join(
        [
            "uv",
            "run",
            "evstereo",
            "train",
            "--config",
            f"configs/table1/{stem}.yaml",
            "--out",
            str(runs / stem),
        ]
    )


# -- evaluation ------------------------------------------------------------------------------------
def make_recording_pipeline(pipe: Any, batch_stats: bool = False) -> Any:
    """``(matcher, on_frame)``: ``pipe`` (or, with ``batch_stats``, a copy of it) and a callback
    for :func:`evaluate_stereo` that keeps prediction and ground-truth statistics in
    ``on_frame.pairs``.

    The statistics (valid ground-truth pixels only) are the disparity range check of docs/recipe.md:
    mean and standard deviation of predicted and true disparity. With ``batch_stats`` every
    BatchNorm layer normalises with the statistics of the current call (as in training; its
    running statistics untouched): a diagnostic for shared-feature nets, whose training-mode
    BatchNorm normalises the left and right views apart while the running statistics mix them.
    """
    from torch.nn.modules.batchnorm import _BatchNorm

    from evstereo.pipeline import StereoPipeline

    class BatchStats(StereoPipeline):
        def left_disparity(self, left, right):  # type: ignore[override]
            norms = [m for m in self.net.modules() if isinstance(m, _BatchNorm)]
            saved = [m.momentum for m in norms]
            for m in norms:
                m.train()
                m.momentum = 0.0
            try:
                return super().left_disparity(left, right)
            finally:
                for m, mom in zip(norms, saved, strict=True):
                    m.eval()
                    m.momentum = mom

    matcher = pipe
    if batch_stats:
        matcher = BatchStats(
            pipe.net,
            pipe.inputs,
            device=pipe.device,
            reconstructor=pipe.reconstructor,
            card=pipe.card,
            source=pipe.source,
        )
    pairs: list[tuple[np.ndarray, np.ndarray]] = []

    def on_frame(frame: Any) -> None:
        p, gt = frame.disparity, frame.ground_truth
        valid = np.isfinite(gt) & np.isfinite(p)
        pairs.append((p[valid].astype(np.float64), gt[valid].astype(np.float64)))

    on_frame.pairs = pairs  # type: ignore[attr-defined]
    return matcher, on_frame


def range_stats(pairs: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, float]:
    """Mean and std of predicted vs true disparity over all valid pixels, and the std ratio."""
    pred = np.concatenate([p for p, _ in pairs])
    gt = np.concatenate([g for _, g in pairs])
    return {
        "pred_mean": float(pred.mean()),
        "pred_std": float(pred.std()),
        "gt_mean": float(gt.mean()),
        "gt_std": float(gt.std()),
        "std_ratio": float(pred.std() / max(gt.std(), 1e-9)),
        "pred_min": float(pred.min()),
        "pred_max": float(pred.max()),
    }


def evaluate_row(
    row: Row, spec: dict[str, Any], runs: Path, data: str, refresh: bool
) -> dict[str, Any]:
    """Evaluate one row (cached); returns ``{"status": "ok", ...}`` or ``{"status": "not run",
    "reason": ...}``."""
    from evstereo.eval.stereo_eval import evaluate_stereo
    from evstereo.pipeline import ModelInputs, StereoPipeline
    from evstereo.stereo.weights import WEIGHTS_NAME, load_stereo_weights, read_card

    if row.needs_recon is not None:
        shipped = ROOT / "src" / "evstereo" / "weights" / f"recon-{row.needs_recon}.safetensors"
        if not shipped.is_file():
            return {
                "status": "not run",
                "reason": f"no shipped recon-{row.needs_recon} weights yet",
            }
    own_recon = spec.get("recon_weights") if row.kind == "baseline" else None
    if own_recon is not None and not (ROOT / str(own_recon)).is_file():
        return {"status": "not run", "reason": f"reconstruction weights {own_recon} absent"}
    run_dir = Path(spec["model"]) if row.kind == "baseline" else runs / row.stem
    weights = run_dir / WEIGHTS_NAME
    if not weights.is_file():
        why = "unfinished (checkpoint only)" if (run_dir / "checkpoint.pt").is_file() else "absent"
        return {"status": "not run", "reason": f"run folder {run_dir} {why}"}
    digest = sha256(weights)
    cache = (runs / row.stem if row.kind == "baseline" else run_dir) / EVAL_CACHE
    if cache.is_file() and not refresh:
        cached = json.loads(cache.read_text(encoding="utf-8"))
        if cached.get("weights_sha256") == digest and cached.get("data_dir") == data:
            return cached
    card = read_card(weights)
    if row.kind == "baseline":
        net = load_stereo_weights(weights)
        inputs = ModelInputs(
            left_channels=int(card["architecture"]["left_modality"]["channels"]),
            right="recon",
            recon=str(spec["recon"]),
            recon_pretrained=True,
            recon_history=int(spec.get("recon_history", 0)),
            recon_weights=None
            if spec.get("recon_weights") is None
            else str(ROOT / str(spec["recon_weights"])),
        )
        pipe = StereoPipeline(net, inputs, card=card, source=str(run_dir))
    else:
        pipe = StereoPipeline.load(run_dir)
    rec, on_frame = make_recording_pipeline(pipe)
    result = evaluate_stereo(rec, data, on_frame=on_frame)
    result["range"] = range_stats(on_frame.pairs)
    if row.features == "shared":
        diag, on_diag = make_recording_pipeline(pipe, batch_stats=True)
        figures = evaluate_stereo(diag, data, limit=DIAG_FRAMES, on_frame=on_diag)
        result["batch_stats_diagnostic"] = {
            "note": "BatchNorm with per-call statistics (left and right views apart), "
            f"{DIAG_FRAMES} frames spread over the set, batches of 4",
            **{k: figures[k] for k in ("epe", "bad1", "bad3", "bad5", "n_frames")},
            "range": range_stats(on_diag.pairs),
        }
    result.pop("per_sequence", None)
    result.update(
        status="ok",
        weights_sha256=digest,
        data_dir=data,
        run_dir=str(run_dir),
        card_command=card.get("command"),
        card_seed=card.get("seed"),
        right_input=inputs.describe() if row.kind == "baseline" else pipe.inputs.describe(),
    )
    cache.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(cache) as tmp:
        Path(tmp).write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return result


def configured_right(spec: dict[str, Any]) -> str:
    """The right input a row's config asks for: ``gray``, ``voxel`` or ``recon:<name>``."""
    data = spec.get("data") or spec
    kind = str(data.get("right_input", "gray"))
    return f"recon:{data.get('recon', 'firenet')}" if kind == "recon" else kind


def cached_row(row: Row, spec: dict[str, Any], runs: Path, data: str) -> dict[str, Any]:
    """A row's cached evaluation when it matches the current weights, else "not run"."""
    from evstereo.train.export import WEIGHTS_NAME

    own_recon = spec.get("recon_weights") if row.kind == "baseline" else None
    if own_recon is not None and not (ROOT / str(own_recon)).is_file():
        return {"status": "not run", "reason": f"reconstruction weights {own_recon} absent"}
    run_dir = Path(spec["model"]) if row.kind == "baseline" else runs / row.stem
    cache = runs / row.stem / EVAL_CACHE
    weights = run_dir / WEIGHTS_NAME
    if cache.is_file() and weights.is_file():
        cached = json.loads(cache.read_text(encoding="utf-8"))
        if cached.get("weights_sha256") == sha256(weights) and cached.get("data_dir") == data:
            return cached
    return {"status": "not run", "reason": "not evaluated in this pass (--only)"}


# -- curves ----------------------------------------------------------------------------------------
def chain_offset(stem: str, runs: Path) -> tuple[int, str | None]:
    """Steps already trained by the run this row warm-starts from (a table1 run), and its stem."""
    path = CONFIG_DIR / f"{stem}.yaml"
    spec = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    init = (spec.get("init_from") or {}).get("path")
    if not init:
        return 0, None
    parent = Path(init).parent
    if parent.parent != runs or "pretrain" in parent.name:  # fine-tuning restarts the count
        return 0, None
    steps = [x["step"] for x in read_metrics(parent) if x.get("kind") == "train"]
    grand_offset = (
        chain_offset(parent.name, runs)[0] if (CONFIG_DIR / f"{parent.name}.yaml").is_file() else 0
    )
    return (max(steps) if steps else 0) + grand_offset, parent.name


def plot_curves(entries: list[dict[str, Any]], runs: Path) -> list[str]:
    """One PNG per loss set (validation EPE vs step, warm-started runs continued after their
    parent) and one with all runs; returns the written paths relative to the repository."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[tuple[str, np.ndarray, np.ndarray]]] = {}
    for entry in entries:
        row: Row = entry["row"]
        if row.kind != "train":
            continue
        val = [x for x in read_metrics(runs / row.stem) if x.get("kind") == "val"]
        if not val:
            continue
        offset, _ = chain_offset(row.stem, runs)
        steps = np.array([x["step"] + offset for x in val], dtype=float)
        epe = np.array([x["epe"] for x in val], dtype=float)
        groups.setdefault(row.losses.split(" (")[0], []).append((row.name, steps, epe))
    written = []
    IMAGES.mkdir(parents=True, exist_ok=True)

    def save(fig: Any, name: str) -> None:
        target = IMAGES / name
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(str(target.relative_to(ROOT)))

    everything = []
    for losses, curves in groups.items():
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        for name, steps, epe in curves:
            ax.plot(steps, epe, marker="o", ms=3, label=name)
            everything.append((name, steps, epe))
        ax.set_xlabel("step (warm-started runs continue their parent's count)")
        ax.set_ylabel("validation EPE (px, first 16 test frames)")
        ax.set_title(f"losses: {losses}")
        ax.grid(alpha=0.3)
        ax.legend()
        slug = losses.replace("+", "-").replace(" ", "-")
        save(fig, f"curve-{slug}.png")
    if everything:
        fig, ax = plt.subplots(figsize=(6.5, 4.0))
        for name, steps, epe in everything:
            ax.plot(steps, epe, marker="o", ms=3, label=name)
        ax.set_xlabel("step")
        ax.set_ylabel("validation EPE (px, first 16 test frames)")
        ax.set_yscale("log")
        ax.set_title("Table 1 runs: validation EPE vs step")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        save(fig, "curves-all.png")
    return written


# -- writing ---------------------------------------------------------------------------------------
def fmt(x: float | None, digits: int = 3, percent: bool = False) -> str:
    if x is None:
        return "—"
    return f"{100 * x:.1f}" if percent else f"{x:.{digits}f}"


def fragment(
    rows: list[dict[str, Any]],
    data: str,
    sgbm: list[dict[str, Any]],
    images: list[str],
    script_command: str,
) -> str:
    lines = [
        "## Table 1 at the CPU scale",
        "",
        f"Written by `{script_command}` (do not edit). Test set `{data}` "
        "(10 sequences, 100 frames, 128x160, every frame with a full 50 ms event window); EPE in "
        "pixels and bad-pixel rates (>1, >3, >5 px, in %) over all valid ground-truth pixels. "
        "AANet at CPU size (`configs/stereo/aanet-cpu.yaml` layout, 48 px range) unless the "
        "`net` column says DeepPruner, one seed per row (seed 0 unless the row says seed 1), "
        "trained for minutes on a shared 2-core CPU: these are not the paper's numbers and the "
        "ranking is what was measured here. `pred std / gt std` is the disparity range check "
        "(predicted against true disparity spread over the valid pixels).",
        "",
        "Training data: supervised pre-training on `data/synth-pretrain-small` (15 "
        "procedural-texture sequences of `configs/sim/synth-pretrain.yaml`), fine-tuning on "
        "`data/synth-target-train-small` (the first 20 sequences of "
        "`configs/sim/synth-target-train.yaml`; the `(longer)` rows continue on all 30 of "
        "`data/synth-target-train`); the self-supervised rows read no ground truth "
        "in training (the logged validation curves use the first 16 test frames and select "
        "nothing: every row is its run's last step); `pretrain (full, longer)` and the "
        "`(full pretrain)` rows use all 40 sequences of `data/synth-pretrain`. The upper bound "
        "here is AANet (CPU), not the paper's DeepPruner. What the table says (which choices "
        "helped, and why the issue's goals are not met at this scale) is read out in "
        "[docs/recipe.md](../recipe.md#evidence).",
        "",
        "**BatchNorm and shared features.** Until commit 'stereo: a shared stem/trunk runs both "
        "views as one batch', a shared feature branch saw the two views in separate calls, so "
        "in training each view was normalised by its own batch statistics while the running "
        "statistics used at evaluation mixed both, and shared nets collapsed at evaluation "
        "(`upper` 9.27 EPE before the fix). Every row here was trained after the fix, and every "
        "fine-tuned row starts from a pre-trained net trained after it. The last column "
        "re-evaluates shared rows (on 40 frames) with per-call batch statistics: a diagnostic, "
        "not the model's figure.",
        "",
        "**DeepPruner rows** use the DeepPruner-style net at CPU size "
        "(`configs/stereo/deeppruner-cpu.yaml` layout: PatchMatch with 8 samples and one "
        "iteration, a confidence range, 5 pruned samples, aggregation over them), pre-trained "
        "on the same data and schedule as the AANet (`dp-pretrain`) and fine-tuned by the same "
        "recipe.",
        "",
        "| row | net | right input | features | losses | EPE | >1 % | >3 % | >5 % "
        "| pred std / gt std | train min | seed | EPE, per-call BN (diagnostic) |",
        "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if r["epe"] is None:
            lines.append(
                f"| {r['name']} | {NET_NAMES[r['network']]} | "
                f"{r['details'].get('right_input', '—')} | {r['features']} | "
                f"{r['losses']} | not run | | | | | | | |"
            )
            continue
        rng = r["details"].get("range") or {}
        ratio = f"{rng['pred_std']:.2f} / {rng['gt_std']:.2f}" if "pred_std" in rng else "—"
        lines.append(
            f"| {r['name']} | {NET_NAMES[r['network']]} | "
            f"{r['details'].get('right_input', '—')} | {r['features']} | "
            f"{r['losses']} | {fmt(r['epe'])} | {fmt(r['bad1'], percent=True)} | "
            f"{fmt(r['bad3'], percent=True)} | {fmt(r['bad5'], percent=True)} | {ratio} | "
            f"{fmt(r['train_minutes'], 1)} | {r['seed'] if r['seed'] is not None else '—'} | "
            f"{diag_epe(r)} |"
        )
    lines += ["", "What each row is, and how it was made:", ""]
    for r in rows:
        about = r["details"].get("about", "")
        if r["epe"] is None:
            lines.append(f"- **{r['name']}**: {about}. Not run: {r['details']['reason']}.")
        else:
            extra = ""
            if r["details"].get("warm_start_from"):
                extra = (
                    f" Warm start from `{r['details']['warm_start_from']}` "
                    f"({r['details']['warm_start_steps']} steps before this run)."
                )
            diag = r["details"].get("batch_stats_diagnostic")
            if diag:
                extra += (
                    f" Diagnostic with per-call BatchNorm statistics ({diag['n_frames']} "
                    f"frames): EPE {fmt(diag['epe'])}, >3 {fmt(diag['bad3'], percent=True)} %, "
                    f"pred std / gt std {diag['range']['pred_std']:.2f} / "
                    f"{diag['range']['gt_std']:.2f}."
                )
            lines.append(f"- **{r['name']}**: {about}.{extra} Command: `{r['command']}`")
    if sgbm:
        lines += [
            "",
            "SGBM anchors (from `docs/results/sgbm.json`, left luminance against the right "
            "image named; the issue's anchor is SGBM on the reconstruction a row uses):",
            "",
        ]
        lines += [
            f"- {anchor_name(a)}: EPE {fmt(a['epe'])}, >1 {fmt(a['bad1'], percent=True)} %, "
            f">3 {fmt(a['bad3'], percent=True)} %, >5 {fmt(a['bad5'], percent=True)} %."
            for a in sgbm
        ]
    lines += goals_block(rows, sgbm)
    lines += [
        "",
        "### The paper's Table 1 (reference only, not measured here)",
        "",
        "Synthetic data, GPU-scale nets trained to convergence (EPE / >1 / >3 / >5 where given):",
        "",
        "| paper row | figures |",
        "|---|---|",
    ]
    lines += [f"| {name} | {figures} |" for name, figures in PAPER]
    if images:
        lines += ["", "### Convergence curves", ""]
        lines += [f"![{Path(p).stem}](../../{p})" for p in images]
    return "\n".join(lines) + "\n"


def sgbm_anchors() -> list[dict[str, Any]]:
    """The SGBM rows of docs/results/sgbm.json with an event input (not the gray frame)."""
    if not SGBM_JSON.is_file():
        return []
    rows = json.loads(SGBM_JSON.read_text(encoding="utf-8")).get("rows", [])
    return [r for r in rows if r.get("name") == "sgbm" and r.get("right_input") != "gray"]


def anchor_name(anchor: dict[str, Any]) -> str:
    """``sgbm`` for the voxel signed sum, else ``sgbm (<right input>)``."""
    right = str(anchor["right_input"])
    return "sgbm" if right == "voxel" else f"sgbm ({right})"


def anchor_row(anchor: dict[str, Any]) -> dict[str, Any]:
    """A table1.json row for one SGBM anchor."""
    return {
        "name": anchor_name(anchor),
        "recon": anchor.get("recon", "none"),
        "network": "sgbm",
        "features": "none",
        "losses": "none (not learned)",
        **{k: anchor[k] for k in ("epe", "bad1", "bad3", "bad5", "command")},
        "seed": None,
        "train_minutes": None,
        "status": "ok",
        "details": {
            "about": f"OpenCV SGBM, right input {anchor['right_input']}",
            "source": "docs/results/sgbm.json",
            "right_input": anchor["right_input"],
        },
    }


GOAL_ROWS = ("all*", "all* (E2VID)", "all* (DeepPruner)", "voxel*")
"""The all-losses-with-* rows the goals are read on: every front end's headline chain."""


def goals_block(rows: list[dict[str, Any]], sgbm: list[dict[str, Any]]) -> list[str]:
    """The issue's two goals, read on every all-losses ``*`` row with a figure: EPE within
    1.3x ``upper``, and at most half the SGBM anchor on the same right input (the voxel
    signed sum for voxel rows, the row's reconstruction otherwise)."""
    by_name = {r["name"]: r for r in rows}
    upper = by_name.get("upper", {}).get("epe")
    anchors = {str(a["right_input"]): a["epe"] for a in sgbm}
    candidates = [
        r
        for r in rows
        if r["epe"] is not None
        and r["network"] != "sgbm"
        and r["features"] == "modality_specific"
        and r["losses"] == "gd+sm+cc+itn"
        and any(r["name"] == g or r["name"].startswith(g + " (") for g in GOAL_ROWS)
    ]
    if upper is None or not candidates:
        return []
    lines = [
        "",
        "### The issue's goals, as measured",
        "",
        f"Goal 1: EPE at most 1.3 x `upper` = {fmt(1.3 * upper)}. Goal 2: EPE at most half "
        "of SGBM on the same right input (the voxel signed sum for voxel rows, the row's "
        "reconstruction for the others; `—` where that anchor was not run). Every "
        "all-losses `*` row:",
        "",
        "| row | right input | EPE | / upper | goal 1 | SGBM anchor | half of it | goal 2 |",
        "|---|---|---:|---:|---|---:|---:|---|",
    ]
    for r in sorted(candidates, key=lambda r: r["epe"]):
        right = str(r["details"].get("right_input", ""))
        anchor = anchors.get(right)
        goal2 = "—" if anchor is None else ("met" if r["epe"] <= 0.5 * anchor else "not met")
        lines.append(
            f"| {r['name']} | {right} | {fmt(r['epe'])} | {r['epe'] / upper:.2f} | "
            f"{'met' if r['epe'] <= 1.3 * upper else 'not met'} | "
            f"{fmt(anchor) if anchor is not None else '—'} | "
            f"{fmt(0.5 * anchor) if anchor is not None else '—'} | {goal2} |"
        )
    return lines


def diag_epe(r: dict[str, Any]) -> str:
    """The per-call BatchNorm diagnostic EPE of a shared row, or a dash."""
    diag = r["details"].get("batch_stats_diagnostic")
    return fmt(diag["epe"]) if diag else "—"


def recipe_block(rows: list[dict[str, Any]], script_command: str) -> str:
    """The evidence block of docs/recipe.md: each measured row's figures and range check."""
    lines = [
        BEGIN,
        f"Written by `{script_command}` from the runs (do not edit); test set as in "
        "`docs/results/table1.md`.",
        "",
        "| row | losses | features | EPE | >3 % | pred std / gt std | EPE, per-call BN "
        "(diagnostic) | train min |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if r["epe"] is None:
            lines.append(f"| {r['name']} | {r['losses']} | {r['features']} | not run | | | | |")
            continue
        rng = r["details"].get("range") or {}
        ratio = f"{rng['std_ratio']:.2f}" if "std_ratio" in rng else "—"
        lines.append(
            f"| {r['name']} | {r['losses']} | {r['features']} | {fmt(r['epe'])} | "
            f"{fmt(r['bad3'], percent=True)} | {ratio} | {diag_epe(r)} | "
            f"{fmt(r['train_minutes'], 1)} |"
        )
    lines.append(END)
    return "\n".join(lines)


def update_recipe(rows: list[dict[str, Any]], script_command: str) -> None:
    """Replace the marked block of docs/recipe.md (when the file has the markers)."""
    if not RECIPE.is_file():
        return
    text = RECIPE.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        return
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    write_text_atomic(RECIPE, head + recipe_block(rows, script_command) + tail)


def ship(
    name: str, rows: list[dict[str, Any]], runs: Path, data: str, model: str = "default"
) -> None:
    """Export row ``name`` as the shipped model ``stereo-<model>`` with its benchmark figures
    in the card."""
    from evstereo.errors import ConfigError
    from evstereo.train.export import export_weights

    row = next((r for r in ROWS if r.name == name), None)
    measured = next((r for r in rows if r["name"] == name), None)
    if row is None or measured is None or measured["epe"] is None:
        raise ConfigError(f"--ship needs a measured row name, got {name!r}")
    if row.kind != "train" or "supervised" in row.losses:
        raise ConfigError(f"--ship takes a self-supervised row (no ground truth), got {name!r}")
    target = export_weights(
        runs / row.stem, ROOT / "src" / "evstereo" / "weights", f"stereo-{model}"
    )
    card_file = target.with_suffix(".json")
    card = json.loads(card_file.read_text(encoding="utf-8"))
    trained = (card.get("train_config") or {}).get("data") or {}
    card.setdefault("data", {}).setdefault("recon_history", trained.get("recon_history", 0))
    card.setdefault("metrics", {})["benchmark"] = {
        "dataset": data,
        "table1_row": name,
        "script": "uv run python scripts/results_table1.py --ship "
        + shlex.quote(name)
        + ("" if model == "default" else f" --ship-as {shlex.quote(model)}"),
        **{k: measured[k] for k in ("epe", "bad1", "bad3", "bad5")},
        "range": measured["details"].get("range"),
        "n_frames": measured["details"].get("n_frames"),
    }
    card["table1_row"] = {
        "name": name,
        "config": f"configs/table1/{row.stem}.yaml",
        "about": row.about,
        "command": measured["command"],
    }
    write_text_atomic(card_file, json.dumps(card, indent=2) + "\n")
    print(f"shipped {name} as {target}", file=sys.stderr)


def train_order() -> list[str]:
    """The stems of every trained row, each after the run its ``init_from`` (or a baseline's
    ``model``) reads: the order in which to train them."""
    stems = [row.stem for row in ROWS if row.kind == "train"]
    parents: dict[str, str | None] = {}
    for stem in stems:
        spec = yaml.safe_load((CONFIG_DIR / f"{stem}.yaml").read_text(encoding="utf-8")) or {}
        source = (spec.get("init_from") or {}).get("path")
        parent = Path(source).parent.name if source else None
        parents[stem] = parent if parent in stems else None
    order: list[str] = []

    def visit(stem: str) -> None:
        if stem in order:
            return
        if parents[stem] is not None:
            visit(parents[stem])
        order.append(stem)

    for stem in stems:
        visit(stem)
    return order


def rows_losing_figures(rows: list[dict[str, Any]], written: Path = JSON_OUT) -> list[str]:
    """Names of the rows that are not run in this pass but have figures in the ``written``
    table: what a pass without their runs would erase."""
    if not written.is_file():
        return []
    try:
        old = json.loads(written.read_text(encoding="utf-8")).get("rows", [])
    except (OSError, ValueError):
        return []
    with_figures = {r.get("name") for r in old if r.get("epe") is not None}
    return [r["name"] for r in rows if r["status"] != "ok" and r["name"] in with_figures]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", default="runs/table1", help="folder of the run folders")
    parser.add_argument("--data", default="data/synth-target-test")
    parser.add_argument("--refresh", action="store_true", help="re-evaluate cached rows")
    parser.add_argument(
        "--ship",
        default=None,
        help="export this row's run as src/evstereo/weights/stereo-default (a never-ground-truth "
        "row) with its test-set figures in the card's metrics",
    )
    parser.add_argument(
        "--ship-as",
        default="default",
        help="the shipped model's name: stereo-<name>.safetensors (default: default)",
    )
    parser.add_argument(
        "--only", nargs="*", default=None, help="evaluate only these rows (others: from cache)"
    )
    parser.add_argument(
        "--allow-missing",
        action="store_true",
        help="write the tables even when rows that they hold figures for have no run here "
        "(those rows become 'not run'); without it such a pass writes nothing and exits 1",
    )
    parser.add_argument(
        "--train-order",
        action="store_true",
        help="print the config stems of the trained rows in an order that trains every run "
        "after the run it starts from, and exit",
    )
    args = parser.parse_args(argv)
    if args.train_order:
        print(" ".join(train_order()))
        return 0
    os.environ.setdefault("EVSTEREO_NO_PROGRESS", "1")
    import torch

    torch.set_num_threads(1)
    runs = Path(args.runs)
    script_command = "uv run python scripts/results_table1.py"
    if args.runs != "runs/table1":
        script_command += f" --runs {args.runs}"
    if args.data != "data/synth-target-test":
        script_command += f" --data {args.data}"
    entries, rows = [], []
    for row in ROWS:
        path = CONFIG_DIR / f"{row.stem}.yaml"
        if not path.is_file():
            continue
        spec = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        print(f"[table1] {row.name} ...", file=sys.stderr, flush=True)
        if args.only is not None and row.name not in args.only:
            result = cached_row(row, spec, runs, args.data)
        else:
            result = evaluate_row(row, spec, runs, args.data, args.refresh)
        entries.append({"row": row, "result": result})
        ok = result.get("status") == "ok"
        lines = read_metrics(runs / row.stem) if row.kind == "train" else []
        offset, parent = chain_offset(row.stem, runs) if row.kind == "train" else (0, None)
        if row.kind == "baseline":
            command = shlex.join(["uv", "run", "python", "scripts/results_table1.py"]) + (
                f"  # evaluates {spec['model']} with right input recon:{spec['recon']}"
            )
            seed = result.get("card_seed") if ok else None
        else:
            command = train_command(row.stem, runs)
            seed = (yaml.safe_load(path.read_text(encoding="utf-8")) or {}).get("seed")
        details: dict[str, Any] = {"about": row.about, "config": f"configs/table1/{row.stem}.yaml"}
        if ok:
            details.update(
                right_input=result.get("right_input"),
                range=result.get("range"),
                d1=finite(result.get("d1")),
                n_frames=result.get("n_frames"),
                n_valid=result.get("n_valid"),
                eval_seconds=result.get("seconds"),
                steps=max((x["step"] for x in lines), default=None),
                card_command=result.get("card_command"),
                batch_stats_diagnostic=result.get("batch_stats_diagnostic"),
            )
            if parent:
                details.update(warm_start_from=parent, warm_start_steps=offset)
        else:
            details.update(reason=result["reason"], right_input=configured_right(spec))
        rows.append(
            {
                "name": row.name,
                "recon": row.recon,
                "network": row.net,
                "features": row.features,
                "losses": row.losses,
                "epe": finite(result.get("epe")) if ok else None,
                "bad1": finite(result.get("bad1")) if ok else None,
                "bad3": finite(result.get("bad3")) if ok else None,
                "bad5": finite(result.get("bad5")) if ok else None,
                "command": command,
                "seed": seed,
                "train_minutes": train_minutes(lines) if ok else None,
                "status": "ok" if ok else "not run",
                "details": details,
            }
        )
    lost = rows_losing_figures(rows)
    if lost and not args.allow_missing:
        shown = ", ".join(lost[:8]) + (f" and {len(lost) - 8} more" if len(lost) > 8 else "")
        print(
            f"[table1] {len(lost)} rows that {JSON_OUT.relative_to(ROOT)} holds figures for have "
            f"no run under {runs} ({shown}); nothing written. Bring their run folders back, or "
            "pass --allow-missing to write them as 'not run'.",
            file=sys.stderr,
        )
        return 1
    sgbm = sgbm_anchors()
    rows += [anchor_row(anchor) for anchor in sgbm]
    images = plot_curves(entries, runs)
    table_rows = [r for r in rows if r["network"] != "sgbm"]
    payload = {
        "dataset": args.data,
        "script": script_command,
        "rows": rows,
        "paper_reference": [{"row": n, "figures": f} for n, f in PAPER],
        "images": images,
    }
    write_text_atomic(JSON_OUT, json.dumps(payload, indent=2) + "\n")
    write_text_atomic(MD_OUT, fragment(table_rows, args.data, sgbm, images, script_command))
    update_recipe(rows, script_command)
    if args.ship is not None:
        ship(args.ship, rows, runs, args.data, args.ship_as)
    for r in rows:
        print(f"{r['name']:>16}  epe={fmt(r['epe'])}  bad3={fmt(r['bad3'], percent=True)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
