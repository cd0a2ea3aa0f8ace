"""The real-image benchmark: every matcher on real left images, right events simulated from the
real right images (:mod:`evstereo.eval.real_cases`), scored against real ground truth.

Rows (``model``), one per matcher and case:

* the shipped stereo models by name (``default``, ``firenet``, ...), zero-shot;
* ``sgbm-voxel``: SGBM of the left luminance against the voxel grid's signed sum;
* ``sgbm-recon``: SGBM against the shipped FireNet reconstruction after 5 earlier windows;
* ``edge-sgbm``: :class:`~evstereo.eval.edge_sgbm.EdgeSgbm`, the classical cross-modal floor;
* ``constant``: the mean true disparity of the case everywhere (an oracle constant: the floor
  any model must beat);
* ``sgbm-intensity``: SGBM on the real intensity pair (the reference; no events), holes left
  as holes;
* ``pretrain-gray``: the intensity-intensity pre-trained net (the shipped ``pretrain-gray``, or
  a run folder) on the real intensity pair, no events: the stereo backbone's own transfer;
* ``adapted``: a model adapted (self-supervised, no ground truth) to the events of one motion
  of the scene, evaluated on the other motions of the same scene, scale and preset. The
  adaptation itself lives in training (:mod:`evstereo.train.adapt`), so the caller passes an
  ``adapter``: a function from the source case to a matcher;
* ``adapted+guided``: the same adapted model guided by SGBM's matches of each case's window
  (:mod:`evstereo.eval.guided`).

Every figure is over the valid ground-truth pixels of the case where the matcher gave a finite
value: ``epe`` (pixels), ``bad1``, ``bad3`` (fractions) and ``coverage``, the fraction of valid
ground-truth pixels the matcher predicted. Every row but ``sgbm-intensity`` is dense (coverage 1).

Every row goes through the :class:`~evstereo.eval.matcher.Matcher` protocol's one-pair
``disparity(left, events, *, t_end_us=None, window_ms=None)`` (a learned net with its front end,
SGBM and edge-SGBM alike, named as :func:`~evstereo.eval.matcher.build_matcher` resolves them).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evstereo.data.middlebury import StereoPair, read_middlebury
from evstereo.errors import ConfigError
from evstereo.eval.guided import GUIDED_SUFFIX, GuidedMatcher
from evstereo.eval.matcher import Matcher, build_matcher
from evstereo.eval.metrics import stereo_metrics
from evstereo.eval.real_cases import DEFAULT_PRESETS, DEFAULT_SCALES, RealCase, build_case
from evstereo.eval.sgbm import SgbmMatcher
from evstereo.eval.sgbm_stereo import SgbmStereo
from evstereo.images import gray_of
from evstereo.pipeline import (
    DEFAULT_MODEL,
    StereoPipeline,
    shipped_stereo_names,
    shipped_stereo_path,
)
from evstereo.progress import make_progress
from evstereo.sim.moving_image import MOTIONS
from evstereo.stereo.weights import read_card

ROW_KEYS = (
    "model",
    "case",
    "scene",
    "motion",
    "preset",
    "scale",
    "epe",
    "bad1",
    "bad3",
    "coverage",
)
"""The keys of every row of ``real.json``."""

CLASSICAL_ROWS = ("sgbm-voxel", "sgbm-recon", "edge-sgbm", "constant", "sgbm-intensity")
"""The rows that need no learned stereo weights."""

ADAPTED = "adapted"
ADAPTED_GUIDED = ADAPTED + GUIDED_SUFFIX
"""The adapted model guided by SGBM's matches (:mod:`evstereo.eval.guided`)."""
PRETRAIN_GRAY = "pretrain-gray"
"""The row of the intensity-intensity net on the real intensity pair."""
ADAPT_SOURCE_MOTION = "pan"
QUICK_SCALES: dict[str, tuple[float, ...]] = {k: v[:1] for k, v in DEFAULT_SCALES.items()}
"""The smaller scale of each scene only."""
QUICK_MOTIONS = ("pan", "jitter")
QUICK_PRESETS = ("clean",)


Adapter = Callable[[RealCase], Any]
"""A function that adapts a model to a case's events (no ground truth) and returns it, or
returns an object with the adapted matcher as ``.pipeline`` and ``.steps``, ``.first_terms``,
``.last_terms`` (an :class:`~evstereo.train.adapt.AdaptResult`), which the report keeps."""


def case_metrics(prediction: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """``{"epe", "bad1", "bad3", "coverage"}`` of one prediction.

    Args:
        prediction: ``(H, W)`` pixels, NaN (or infinite) where the matcher gave none.
        truth: ``(H, W)`` pixels, NaN or 0 unknown.

    Returns:
        EPE and bad-k rates over the valid ground-truth pixels with a finite prediction,
        ``coverage`` the share of valid ground-truth pixels with one; NaN figures without any.

    Examples:
        >>> m = case_metrics(np.array([1.0, np.nan, 5.0]), np.array([1.0, 2.0, 3.0]))
        >>> m["epe"], m["bad1"], round(m["coverage"], 3)
        (1.0, 0.5, 0.667)
    """

    pred = np.asarray(prediction, np.float64)
    gt = np.asarray(truth, np.float64)
    valid = np.isfinite(gt) & (gt > 0)
    covered = valid & np.isfinite(pred)
    n_valid = int(valid.sum())
    figures = stereo_metrics(np.where(covered, pred, 0.0), gt, covered)
    return {
        "epe": float(figures["epe"]),
        "bad1": float(figures["bad1"]),
        "bad3": float(figures["bad3"]),
        "coverage": float(covered.sum() / n_valid) if n_valid else math.nan,
    }


def intensity_sgbm(pair: StereoPair, max_disp_px: float = 48) -> np.ndarray:
    """SGBM on a real intensity pair (a case's ``pair``): ``(H, W)`` float32, NaN holes."""
    return SgbmMatcher(max_disp_px=max_disp_px, fill=False).match(pair.left, pair.right)


def build_matchers(
    models: Sequence[str], *, device: str = "cpu", pretrain_model: str | Path | None = None
) -> dict[str, Matcher]:
    """The matchers of ``models`` (row names; a shipped model's name or a run folder), except
    ``constant``, ``sgbm-intensity``, ``adapted`` and ``adapted+guided``, which depend on the
    case.
    ``pretrain-gray`` loads ``pretrain_model`` (default: the shipped ``pretrain-gray``).

    Raises:
        WeightsError: a model without weights.
        ConfigError: ``pretrain-gray`` names a net that takes events, not a right image.
    """

    out: dict[str, Matcher] = {}
    for name in models:
        if name in ("constant", "sgbm-intensity", ADAPTED, ADAPTED_GUIDED):
            continue
        if name == "sgbm-voxel":
            out[name] = SgbmStereo("voxel", fill=True)
        elif name == "sgbm-recon":
            out[name] = SgbmStereo("recon:firenet", recon_history=5, fill=True)
        elif name == PRETRAIN_GRAY:
            net = StereoPipeline.load(pretrain_model or PRETRAIN_GRAY, device=device)
            if net.inputs.right != "gray":
                raise ConfigError(
                    f"{PRETRAIN_GRAY} needs an intensity-intensity net (right input gray); "
                    f"{net.source} takes {net.inputs.describe()}"
                )
            out[name] = net
        else:
            out[name] = build_matcher(name, device=device)
    return out


def _takes_events(name: str) -> bool:
    card = read_card(shipped_stereo_path(name))
    return card.get("data", {}).get("right_input") != "gray"


def default_models() -> list[str]:
    """Every shipped event stereo model, ``default+guided`` (``default`` guided by
    ``sgbm-voxel``'s confident matches, :mod:`evstereo.eval.guided`), then the classical rows,
    ``pretrain-gray`` when an intensity-intensity net of that name ships, ``adapted`` and
    ``adapted+guided`` (the adapted model guided by SGBM's matches)."""

    names = shipped_stereo_names()
    events = [n for n in names if _takes_events(n)]
    guided = [DEFAULT_MODEL + GUIDED_SUFFIX] if DEFAULT_MODEL in events else []
    gray = [PRETRAIN_GRAY] if PRETRAIN_GRAY in names and not _takes_events(PRETRAIN_GRAY) else []
    return [*events, *guided, *CLASSICAL_ROWS, *gray, ADAPTED, ADAPTED_GUIDED]


@dataclass(frozen=True)
class BenchmarkGrid:
    """Which cases to run.

    Attributes:
        scales: scene folder name -> scale factors.
        motions: right-camera motions; presets: simulator presets.
        adapt_motion: the motion whose events the ``adapted`` row adapts on (that motion's
            own cases get no ``adapted`` row).
        adapt_presets: the presets that get an ``adapted`` row (adaptation is slow on a CPU).
        adapt_scales: per scene, the scales that get one (None: every scale).
    """

    scales: Mapping[str, Sequence[float]]
    motions: Sequence[str] = MOTIONS
    presets: Sequence[str] = DEFAULT_PRESETS
    adapt_motion: str = ADAPT_SOURCE_MOTION
    adapt_presets: Sequence[str] = DEFAULT_PRESETS
    adapt_scales: Mapping[str, Sequence[float]] | None = None

    @classmethod
    def full(cls) -> BenchmarkGrid:
        """3 scenes x 2 scales x 4 motions x 2 presets (48 cases)."""
        return cls(scales=DEFAULT_SCALES)

    @classmethod
    def standard(cls) -> BenchmarkGrid:
        """The smaller scale of each scene x 4 motions x 2 presets (24 cases), adaptation on
        the clean preset: what a 2-core CPU runs in well under an hour."""
        return cls(scales=QUICK_SCALES, adapt_presets=("clean",))

    @classmethod
    def quick(cls) -> BenchmarkGrid:
        """The smaller scale, pan and jitter, the clean preset (6 cases)."""
        return cls(scales=QUICK_SCALES, motions=QUICK_MOTIONS, presets=QUICK_PRESETS)

    def adapts(self, scene: str, scale: float, preset: str) -> bool:
        if preset not in self.adapt_presets:
            return False
        return self.adapt_scales is None or scale in self.adapt_scales.get(scene, ())


def _row(name: str, case: RealCase, figures: Mapping[str, float]) -> dict[str, Any]:
    return {
        "model": name,
        "case": case.name,
        "scene": case.scene,
        "motion": case.motion,
        "preset": case.preset,
        "scale": round(case.scale, 6),
        **{k: figures[k] for k in ("epe", "bad1", "bad3", "coverage")},
    }


def evaluate_case(
    case: RealCase,
    matchers: Mapping[str, Matcher],
    models: Iterable[str],
    seconds: dict[str, float] | None = None,
) -> list[dict[str, Any]]:
    """The rows of one case for ``models`` (names of ``matchers``, plus ``constant`` and
    ``sgbm-intensity``); each model's prediction time is added to ``seconds`` when given."""
    rows = []
    truth = case.disparity
    for name in models:
        t0 = time.perf_counter()
        if name == "constant":
            prediction = np.full(truth.shape, np.nanmean(truth[truth > 0]), np.float32)
        elif name == "sgbm-intensity":
            prediction = intensity_sgbm(case.pair)
        elif name == PRETRAIN_GRAY and name in matchers:
            prediction = matchers[name].disparity(case.left, gray_of(case.pair.right))
        elif name in matchers:
            prediction = matchers[name].disparity(case.left, case.events, t_end_us=case.t_end_us)
        else:
            continue
        if seconds is not None:
            seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - t0
        rows.append(_row(name, case, case_metrics(prediction, truth)))
    return rows


def run_real_benchmark(
    data_dir: str | Path,
    *,
    models: Sequence[str] | None = None,
    grid: BenchmarkGrid | None = None,
    adapter: Adapter | None = None,
    device: str = "cpu",
    seed: int = 0,
    pretrain_model: str | Path | None = None,
) -> dict[str, Any]:
    """Run the benchmark over ``grid`` (default :meth:`BenchmarkGrid.full`).

    Args:
        data_dir: a folder of Middlebury scene folders (``middlebury2003-cones``, ...).
        models: row names (default :func:`default_models`); ``adapted`` needs ``adapter``.
        grid: the cases (default :meth:`BenchmarkGrid.full`).
        adapter: adapts a model to a source case's events and returns it; without one, the
            ``adapted`` rows are left out.
        device: where the nets run.
        seed: the cases' seed.
        pretrain_model: the intensity-intensity net of the ``pretrain-gray`` rows (a run
            folder or weights); default the shipped ``pretrain-gray``.

    Returns:
        ``{"rows": [...], "cases": [case names], "models": [...], "seconds", "grid",
        "adapted": {...} | None}``; rows carry :data:`ROW_KEYS`.

    Raises:
        ConfigError: no scene folder under ``data_dir``, or an unknown row name.
        WeightsError: a model without weights.
    """

    start = time.perf_counter()
    grid = grid or BenchmarkGrid.full()
    models = list(default_models() if models is None else models)
    data_dir = Path(data_dir)
    scenes = [s for s in grid.scales if (data_dir / s).is_dir()]
    if not scenes:
        raise ConfigError(
            f"no Middlebury scene folder ({', '.join(grid.scales)}) under {data_dir}; pass "
            "--data DIR, a folder holding them"
        )
    matchers = build_matchers(models, device=device, pretrain_model=pretrain_model)
    adapted_rows = [m for m in (ADAPTED, ADAPTED_GUIDED) if m in models]
    use_adapter = bool(adapted_rows) and adapter is not None
    total = sum(len(grid.scales[s]) for s in scenes) * len(grid.motions) * len(grid.presets)
    rows: list[dict[str, Any]] = []
    cases: list[str] = []
    adapted_log: list[dict[str, Any]] = []
    seconds: dict[str, float] = {}
    with make_progress() as bar:
        task = bar.add_task("real-image benchmark", total=total)
        for scene in scenes:
            full = read_middlebury(data_dir / scene)
            for scale in grid.scales[scene]:
                for preset in grid.presets:
                    adapted = None
                    if use_adapter and grid.adapts(scene, scale, preset):
                        source = build_case(
                            data_dir / scene, grid.adapt_motion, preset, scale, pair=full, seed=seed
                        )
                        t0 = time.perf_counter()
                        assert adapter is not None
                        adapted = adapter(source)
                        entry = {"source": source.name, "seconds": 0.0}
                        if hasattr(adapted, "pipeline"):  # an AdaptResult: keep its record
                            entry["steps"] = int(adapted.steps)
                            entry["loss_first"] = adapted.first_terms.get("total")
                            entry["loss_last"] = adapted.last_terms.get("total")
                            adapted = adapted.pipeline
                        entry["seconds"] = round(time.perf_counter() - t0, 1)
                        adapted_log.append(entry)
                    for motion in grid.motions:
                        case = build_case(
                            data_dir / scene, motion, preset, scale, pair=full, seed=seed
                        )
                        cases.append(case.name)
                        rows.extend(evaluate_case(case, matchers, models, seconds))
                        if adapted is not None and motion != grid.adapt_motion:
                            runs = {ADAPTED: adapted}
                            if ADAPTED_GUIDED in adapted_rows:
                                runs[ADAPTED_GUIDED] = GuidedMatcher(adapted)
                            rows.extend(evaluate_case(case, runs, adapted_rows, seconds))
                        bar.advance(task)
    return {
        "rows": rows,
        "cases": cases,
        "models": models,
        "seconds": round(time.perf_counter() - start, 1),
        "predict_seconds": {k: round(v, 2) for k, v in seconds.items()},
        "grid": {
            "scales": {k: [round(v, 6) for v in grid.scales[k]] for k in scenes},
            "motions": list(grid.motions),
            "presets": list(grid.presets),
            "adapt_motion": grid.adapt_motion,
            "adapt_presets": list(grid.adapt_presets),
            "adapt_scales": None
            if grid.adapt_scales is None
            else {k: [round(v, 6) for v in grid.adapt_scales[k]] for k in scenes},
        },
        "adapted": adapted_log if use_adapter else None,  # the source case and seconds of each
    }


def summary(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per model, the plain means over its cases of ``epe``, ``bad1``, ``bad3``,
    ``coverage``, with ``cases`` (the count), in the order models first appear."""
    order: list[str] = []
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for row in rows:
        if row["model"] not in groups:
            order.append(row["model"])
        groups.setdefault(row["model"], []).append(row)
    out = []
    for name in order:
        group = groups[name]
        means = {
            k: float(np.nanmean([r[k] for r in group])) if group else math.nan
            for k in ("epe", "bad1", "bad3", "coverage")
        }
        out.append({"model": name, "cases": len(group), **means})
    return out


__all__ = [
    "ADAPTED",
    "ADAPTED_GUIDED",
    "CLASSICAL_ROWS",
    "ROW_KEYS",
    "BenchmarkGrid",
    "build_matchers",
    "case_metrics",
    "default_models",
    "evaluate_case",
    "run_real_benchmark",
    "summary",
]
