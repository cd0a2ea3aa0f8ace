"""Evaluation of a stereo model (or the SGBM anchor) on a synthetic data set with ground truth.

:func:`evaluate_stereo` predicts the left-view disparity of every frame of a folder written by
``evstereo simulate`` and sums the figures of :mod:`evstereo.eval.metrics` over valid
ground-truth pixels only: overall (pixel-weighted), per sequence, and the plain means over
sequences and frames.

For SGBM the left input is the left frame's luminance and the right input one of:

* ``gray``: the right sensor's gray frame (ground truth of the simulator, an upper-bound-style
  input no event camera gives);
* ``voxel``: the voxel grid's signed sum over time as an 8-bit image (no reconstruction);
* ``recon:<name>``: a reconstruction of the voxel grid (``filter`` needs no weights; ``e2vid``
  and ``firenet`` need shipped weights).

The default (``None``) is the first learned reconstruction with shipped weights, else ``voxel``.
SGBM's invalid pixels are filled along the row (:func:`~evstereo.eval.sgbm.fill_invalid_horizontal`)
before the metrics; the share of valid ground-truth pixels SGBM left invalid is reported as
``sgbm_invalid_fraction``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from evstereo.data.synthetic import HISTORY_KEY
from evstereo.errors import ConfigError, WeightsError
from evstereo.eval.metrics import METRIC_KEYS, MetricsAccumulator
from evstereo.eval.sgbm import (
    SgbmMatcher,
    fill_invalid_horizontal,
    signed_sum_uint8,
    to_gray_uint8,
)

SGBM_NUM_BINS = 5
SGBM_WINDOW_MS = 50.0
"""The voxel grid of SGBM's event inputs: the training defaults (5 bins over 50 ms)."""

LEARNED_RECONS = ("firenet", "e2vid")


def default_sgbm_right() -> tuple[str, str]:
    """``(right input, note)``: a learned reconstruction with shipped weights, else ``voxel``."""
    from evstereo.recon import shipped_weights_path

    for name in LEARNED_RECONS:
        if shipped_weights_path(name).is_file():
            return f"recon:{name}", f"the shipped {name} reconstruction"
    return "voxel", (
        "no reconstruction weights ship with this copy, so the right input is the voxel grid's "
        "signed sum as an 8-bit image (no reconstruction)"
    )


def _parse_right(right: str) -> tuple[str, str | None]:
    kind, _, name = right.partition(":")
    if kind in ("gray", "voxel") and not name:
        return kind, None
    if kind == "recon" and name:
        return kind, name
    raise ConfigError(f"the right input must be 'gray', 'voxel' or 'recon:<name>', got {right!r}")


class _SgbmRunner:
    """SGBM with its right-input preparation, on a collated batch."""

    def __init__(
        self,
        right: str,
        max_disp_px: float | None,
        recon_history: int = 0,
        recon_weights: str | Path | None = None,
    ) -> None:
        self.kind, recon = _parse_right(right)
        self.recon_history = int(recon_history)
        if self.recon_history < 0 or (self.recon_history and recon is None):
            raise ConfigError(
                f"recon_history {recon_history} needs a --right recon:<name> input and must be >= 0"
            )
        if recon_weights is not None and recon in (None, "filter"):
            raise ConfigError(
                "recon weights need a --right recon:<name> input with a learned reconstructor "
                f"(e2vid, firenet), not {right!r}"
            )
        # equalise intensity-like inputs only: the signed voxel sum is mostly mid gray
        self.matcher = SgbmMatcher(
            **({} if max_disp_px is None else {"max_disp_px": float(max_disp_px)}),
            equalize=self.kind != "voxel",
        )
        self.reconstructor = None
        if recon is not None:
            from evstereo.recon import build

            try:
                self.reconstructor = build(recon, pretrained=True, weights=recon_weights)
            except WeightsError as exc:
                raise WeightsError(
                    f"the right input {right!r} needs trained weights: {exc}; use --right voxel "
                    "or --right recon:filter"
                ) from exc
        self.invalid = 0
        self.counted = 0

    def right_image(self, sample: dict[str, Any], i: int) -> np.ndarray:
        if self.kind == "gray":
            return sample["right_gray"][i, 0].numpy()
        voxel = sample["right_voxel"][i]
        if self.kind == "voxel":
            return signed_sum_uint8(voxel.numpy())
        assert self.reconstructor is not None
        windows = voxel[None, None]
        if self.recon_history:
            windows = torch.cat([sample[HISTORY_KEY][i][None], windows], dim=1)
        image = self.reconstructor.run_windows(windows, duration_us=SGBM_WINDOW_MS * 1e3)
        return image[0, 0].cpu().numpy()

    def predict(self, batch: dict[str, Any]) -> list[np.ndarray]:
        out = []
        for i in range(batch["left"].shape[0]):
            left = to_gray_uint8(batch["left"][i].permute(1, 2, 0).numpy())
            raw = self.matcher.match(left, self.right_image(batch, i))
            gt = batch["disparity_left"][i, 0].numpy()
            valid = np.isfinite(gt) & (gt > 0)
            self.invalid += int(np.isnan(raw[valid]).sum())
            self.counted += int(valid.sum())
            out.append(fill_invalid_horizontal(raw))
        return out


def _pick(n: int, limit: int | None) -> list[int]:
    """``limit`` indices spread evenly over ``range(n)`` (all when ``None``)."""
    if limit is not None and limit < 1:
        raise ConfigError(f"limit must be >= 1, got {limit}")
    if limit is None or limit >= n:
        return list(range(n))
    return sorted({int(round(k)) for k in np.linspace(0, n - 1, limit)})


def evaluate_stereo(
    model: Any,
    data_dir: str | Path,
    *,
    max_disp: float | None = None,
    limit: int | None = None,
    right: str | None = None,
    recon_history: int = 0,
    recon_weights: str | Path | None = None,
    batch_size: int = 4,
    device: str = "cpu",
) -> dict[str, Any]:
    """Evaluate ``model`` on every frame of a synthetic data set with ground truth.

    Args:
        model: a :class:`~evstereo.pipeline.StereoPipeline`, ``"sgbm"``, ``"edge-sgbm"`` (or an
            :class:`~evstereo.eval.edge_sgbm.EdgeSgbm`), or a name or path
            for :meth:`StereoPipeline.load`.
        data_dir: a folder written by ``evstereo simulate``.
        max_disp: ground truth at or above this disparity is left out, and SGBM searches this
            range (default: all valid ground truth; SGBM searches 48 px).
        limit: evaluate this many frames, spread evenly over the set (default all).
        right: SGBM's right input (``gray``, ``voxel``, ``recon:<name>``; default see the
            module docstring); a model takes its right input from its card.
        recon_history: for SGBM with ``recon:<name>``, the earlier windows the reconstructor
            steps through before each frame's own (a model's is in its card).
        recon_weights: for SGBM with ``recon:<name>``, a ``.safetensors`` file of that
            reconstructor to use instead of the shipped weights (a model's is in its card).
        batch_size: frames per net pass.
        device: where a loaded model runs.

    Returns:
        ``{"model", "data_dir", "right_input", "right_input_note", "max_disp", "limit",
        "n_frames", "epe", "bad1", "bad3", "bad5", "d1", "n_valid", "n_nonfinite",
        "per_sequence": {name: {metrics..., "n_frames"}}, "sequence_mean", "frame_mean",
        "seconds"}``, plus ``"sgbm"`` (parameters, ``invalid_fraction``) for SGBM or
        ``"card"`` (the model card's command, data, seed) for a net. Rates are fractions.

    Raises:
        FormatError: ``data_dir`` is not a synthetic data set.
        WeightsError: a model or reconstruction without weights.
        ConfigError: a bad ``right`` or ``limit``.
    """
    from torch.utils.data import DataLoader, Subset

    from evstereo.data import SyntheticStereo, collate
    from evstereo.eval.edge_sgbm import EdgeSgbm, evaluate_on_synthetic
    from evstereo.pipeline import StereoPipeline, recon_weights_tag, right_input_label
    from evstereo.progress import track

    if isinstance(model, EdgeSgbm) or model == "edge-sgbm":
        if right is not None or recon_history or recon_weights is not None:
            raise ConfigError("--right, --recon-history and --recon-weights apply to sgbm only")
        matcher = model if isinstance(model, EdgeSgbm) else EdgeSgbm(max_disp_px=max_disp or 48)
        return evaluate_on_synthetic(matcher, data_dir, max_disp=max_disp, limit=limit)
    start = time.perf_counter()
    is_sgbm = isinstance(model, str) and model == "sgbm"
    report: dict[str, Any] = {}
    if is_sgbm:
        note = "given"
        if right is None:
            right, note = default_sgbm_right()
        elif right == "gray":
            note = "the right sensor's gray frame: ground truth of the simulator, an upper bound"
        elif right == "voxel":
            note = "the voxel grid's signed sum as an 8-bit image (no reconstruction)"
        elif right.startswith("recon:"):
            note = (
                f"the {right[6:]} reconstruction of the voxel grid (one window, fresh state)"
                if not recon_history
                else f"the {right[6:]} reconstruction of the voxel grid after "
                f"{recon_history} earlier windows (recurrent, from a fresh state)"
            )
        runner = _SgbmRunner(right, max_disp, recon_history, recon_weights)
        num_bins, window_ms, name = SGBM_NUM_BINS, SGBM_WINDOW_MS, "sgbm"
        history = runner.recon_history
        label = right_input_label(f"{right}{recon_weights_tag(recon_weights)}", history)
        if recon_weights is not None:
            note += f", weights {recon_weights}"
    else:
        if right is not None or recon_history or recon_weights is not None:
            raise ConfigError(
                "--right, --recon-history and --recon-weights apply to sgbm only; a model's "
                "right input is in its card"
            )
        pipe = (
            model
            if isinstance(model, StereoPipeline)
            else StereoPipeline.load(model, device=device)
        )
        num_bins, window_ms = pipe.inputs.num_bins, pipe.inputs.window_ms
        history = pipe.inputs.recon_history
        label, note = pipe.inputs.describe(), "from the model card"
        name = pipe.source or pipe.describe()
        report["card"] = {k: pipe.card.get(k) for k in ("command", "data", "seed", "metrics")}
    dataset = SyntheticStereo(
        data_dir,
        with_ground_truth=True,
        num_bins=num_bins,
        window_ms=window_ms,
        history_windows=history,
    )
    if len(dataset) == 0:
        raise ConfigError(f"{data_dir} holds no frame with a full {window_ms} ms event window")
    indices = _pick(len(dataset), limit)
    loader = DataLoader(
        Subset(dataset, indices),
        batch_size=max(1, int(batch_size)),
        shuffle=False,
        collate_fn=collate,
    )
    acc = MetricsAccumulator(max_disp_px=max_disp)
    frames: dict[str, int] = {}
    batches = -(-len(indices) // max(1, int(batch_size)))
    for batch in track(loader, f"evaluating {name}", total=batches):
        if is_sgbm:
            preds = runner.predict(batch)
        else:
            left, right_t = pipe.prepare_batch(batch)
            d_left, _ = pipe.predict_batch(left, right_t)
            preds = [d[0].cpu().numpy() for d in d_left]
        for pred, gt, seq in zip(preds, batch["disparity_left"], batch["sequence"], strict=True):
            acc.update(pred, gt[0].numpy(), sequence=seq)
            frames[seq] = frames.get(seq, 0) + 1
    result = acc.result()
    per_sequence = {
        seq: {**figures, "n_frames": frames[seq]} for seq, figures in result["per_sequence"].items()
    }
    overall = result["overall"]
    out: dict[str, Any] = {
        "model": str(name),
        "data_dir": str(data_dir),
        "right_input": label,
        "right_input_note": note,
        "max_disp": max_disp,
        "limit": limit,
        "n_frames": result["n_frames"],
        **{k: overall[k] for k in (*METRIC_KEYS, "n_valid", "n_nonfinite")},
        "per_sequence": per_sequence,
        "sequence_mean": result["sequence_mean"],
        "frame_mean": result["frame_mean"],
        **report,
    }
    if is_sgbm:
        out["sgbm"] = {
            **runner.matcher.params(),
            "invalid_fraction": runner.invalid / runner.counted if runner.counted else None,
            "num_bins": num_bins,
            "window_ms": window_ms,
            "recon_history": history,
        }
    out["seconds"] = round(time.perf_counter() - start, 3)
    return out


__all__ = ["default_sgbm_right", "evaluate_stereo"]
