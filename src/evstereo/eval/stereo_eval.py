"""One evaluation loop over any matcher, on a synthetic data set with ground truth.

:func:`predict_frames` runs a :class:`~evstereo.eval.Matcher` over batches and yields one
:class:`FramePrediction` per frame (NaN-invalid pixels filled along the row with
:func:`~evstereo.eval.sgbm.fill_invalid_horizontal`, their share over valid ground truth kept);
:func:`score_frames` sums the figures of :mod:`evstereo.eval.metrics` over valid ground-truth
pixels only: overall (pixel-weighted), per sequence, and the plain means over sequences and
frames. :func:`evaluate_stereo` does both over a folder written by ``evstereo simulate`` and
reports; training's validation (:func:`evstereo.train.evaluate`) calls the same two functions.

SGBM's right inputs are described in :mod:`evstereo.eval.sgbm_stereo`; the share of valid
ground-truth pixels SGBM left invalid is reported as ``sgbm.invalid_fraction``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from torch.utils.data import DataLoader, Dataset, Subset

from evstereo.data import SyntheticStereo, collate
from evstereo.errors import ConfigError
from evstereo.eval.matcher import Matcher, build_matcher
from evstereo.eval.metrics import METRIC_KEYS, MetricsAccumulator
from evstereo.eval.sgbm import fill_invalid_horizontal
from evstereo.eval.sgbm_stereo import SGBM_NUM_BINS, SGBM_WINDOW_MS, default_sgbm_right
from evstereo.progress import track

__all__ = [
    "SGBM_NUM_BINS",
    "SGBM_WINDOW_MS",
    "FramePrediction",
    "default_sgbm_right",
    "evaluate_stereo",
    "predict_frames",
    "score_frames",
]


@dataclass(frozen=True)
class FramePrediction:
    """One frame's prediction beside its ground truth.

    Attributes:
        sequence: the frame's sequence name.
        frame_index: its index in the sequence (``-1`` when the batch has none).
        disparity: ``(H, W)`` float32 left-view disparity, pixels, invalid pixels filled.
        ground_truth: ``(H, W)`` float32, NaN invalid.
        n_invalid: pixels of valid ground truth (finite, > 0) that the matcher left NaN.
        n_counted: pixels of valid ground truth.
    """

    sequence: str
    frame_index: int
    disparity: np.ndarray
    ground_truth: np.ndarray
    n_invalid: int
    n_counted: int


def predict_frames(
    matcher: Matcher, batches: Iterable[Mapping[str, Any]]
) -> Iterator[FramePrediction]:
    """Run ``matcher`` over collated batches (``left``, the right input's keys,
    ``disparity_left``, ``sequence``) and yield each frame's :class:`FramePrediction`."""
    for batch in batches:
        predictions = matcher.disparity_batch(batch).detach().cpu().numpy()
        indices = batch.get("frame_index")
        for i, (pred, gt, seq) in enumerate(
            zip(predictions, batch["disparity_left"], batch["sequence"], strict=True)
        ):
            raw = pred[0].astype(np.float32, copy=False)
            truth = gt[0].numpy()
            valid = np.isfinite(truth) & (truth > 0)
            invalid = np.isnan(raw)
            yield FramePrediction(
                sequence=str(seq),
                frame_index=-1 if indices is None else int(indices[i]),
                disparity=fill_invalid_horizontal(raw) if invalid.any() else raw,
                ground_truth=truth,
                n_invalid=int(invalid[valid].sum()),
                n_counted=int(valid.sum()),
            )


def score_frames(
    frames: Iterable[FramePrediction], *, max_disp_px: float | None = None
) -> dict[str, Any]:
    """The figures of ``frames``: :meth:`MetricsAccumulator.result` (``overall``,
    ``per_sequence``, ``sequence_mean``, ``frame_mean``, ``n_frames``) plus ``frames_per_sequence``
    and ``invalid_fraction`` (the share of valid ground truth the matcher left invalid; None
    without valid ground truth)."""
    acc = MetricsAccumulator(max_disp_px=max_disp_px)
    counts: dict[str, int] = {}
    invalid = counted = 0
    for frame in frames:
        acc.update(frame.disparity, frame.ground_truth, sequence=frame.sequence)
        counts[frame.sequence] = counts.get(frame.sequence, 0) + 1
        invalid += frame.n_invalid
        counted += frame.n_counted
    return {
        **acc.result(),
        "frames_per_sequence": counts,
        "invalid_fraction": invalid / counted if counted else None,
    }


def _pick(n: int, limit: int | None) -> list[int]:
    """``limit`` indices spread evenly over ``range(n)`` (all when ``None``)."""
    if limit is not None and limit < 1:
        raise ConfigError(f"limit must be >= 1, got {limit}")
    if limit is None or limit >= n:
        return list(range(n))
    return sorted({int(round(k)) for k in np.linspace(0, n - 1, limit)})


def evaluate_stereo(
    model: Matcher | str | Path,
    data_dir: str | Path | Dataset,
    *,
    max_disp: float | None = None,
    limit: int | None = None,
    right: str | None = None,
    recon_history: int = 0,
    recon_weights: str | Path | None = None,
    batch_size: int = 4,
    device: str = "cpu",
    on_frame: Callable[[FramePrediction], None] | None = None,
) -> dict[str, Any]:
    """Evaluate any matcher on every frame of a synthetic data set with ground truth.

    Args:
        model: a matcher (:class:`~evstereo.pipeline.StereoPipeline`, SGBM, ...) or a name for
            :func:`~evstereo.eval.build_matcher` (``"sgbm"``, a stereo model's name or path).
        data_dir: a folder written by ``evstereo simulate``, or a
            :class:`~evstereo.data.SyntheticStereo` with ground truth (and the matcher's bins,
            window and history windows).
        max_disp: ground truth at or above this disparity is left out, and SGBM searches this
            range (default: all valid ground truth; SGBM searches 48 px).
        limit: evaluate this many frames, spread evenly over the set (default all).
        right, recon_history, recon_weights: a named classical matcher's right input
            (``gray``, ``voxel``, ``recon:<name>``; see :mod:`evstereo.eval.sgbm_stereo`), its
            earlier windows and reconstruction weights; a model takes them from its card.
        batch_size: frames per batch.
        device: where a loaded model runs.
        on_frame: called with each frame's :class:`FramePrediction` (to keep predictions).

    Returns:
        ``{"model", "data_dir", "right_input", "right_input_note", "max_disp", "limit",
        "n_frames", "epe", "bad1", "bad3", "bad5", "d1", "n_valid", "n_nonfinite",
        "per_sequence": {name: {metrics..., "n_frames"}}, "sequence_mean", "frame_mean",
        "seconds"}``, plus ``"sgbm"`` (parameters, ``invalid_fraction``) for SGBM or
        ``"card"`` (the model card's command, data, seed) for a net. Rates are fractions.

    Raises:
        FormatError: ``data_dir`` is not a synthetic data set.
        WeightsError: a model or reconstruction without weights.
        ConfigError: a bad ``right`` or ``limit``, or right-input options for a model.
    """
    start = time.perf_counter()
    matcher = build_matcher(
        model,
        device=device,
        right=right,
        recon_history=recon_history,
        recon_weights=recon_weights,
        max_disp_px=max_disp,
    )
    inputs = matcher.inputs
    if isinstance(data_dir, Dataset):
        dataset = data_dir
    else:
        dataset = SyntheticStereo(
            data_dir,
            with_ground_truth=True,
            num_bins=inputs.num_bins,
            window_ms=inputs.window_ms,
            history_windows=inputs.recon_history,
        )
    if len(dataset) == 0:
        raise ConfigError(
            f"{data_dir} holds no frame with a full {inputs.window_ms} ms event window"
        )
    indices = _pick(len(dataset), limit)
    size = max(1, int(batch_size))
    loader = DataLoader(
        Subset(dataset, indices), batch_size=size, shuffle=False, collate_fn=collate
    )
    batches = track(loader, f"evaluating {matcher.name}", total=-(-len(indices) // size))
    frames = predict_frames(matcher, batches)
    if on_frame is not None:
        frames = _observed(frames, on_frame)
    result = score_frames(frames, max_disp_px=max_disp)
    counts = result["frames_per_sequence"]
    per_sequence = {
        seq: {**figures, "n_frames": counts[seq]} for seq, figures in result["per_sequence"].items()
    }
    overall = result["overall"]
    out: dict[str, Any] = {
        "model": str(matcher.name),
        "data_dir": str(data_dir),
        "right_input": getattr(matcher, "right_label", None) or inputs.describe(),
        "right_input_note": getattr(matcher, "note", "from the model card"),
        "max_disp": max_disp,
        "limit": limit,
        "n_frames": result["n_frames"],
        **{k: overall[k] for k in (*METRIC_KEYS, "n_valid", "n_nonfinite")},
        "per_sequence": per_sequence,
        "sequence_mean": result["sequence_mean"],
        "frame_mean": result["frame_mean"],
    }
    card = getattr(matcher, "card", None)
    if card is not None:
        out["card"] = {k: card.get(k) for k in ("command", "data", "seed", "metrics")}
    report = getattr(matcher, "report", None)
    if report is not None:
        out[matcher.name] = {**report(), "invalid_fraction": result["invalid_fraction"]}
    out["seconds"] = round(time.perf_counter() - start, 3)
    return out


def _observed(
    frames: Iterator[FramePrediction], on_frame: Callable[[FramePrediction], None]
) -> Iterator[FramePrediction]:
    for frame in frames:
        on_frame(frame)
        yield frame
