"""Stereo accuracy metrics over valid ground-truth pixels: EPE, bad-pixel rates, KITTI D1.

Every figure is a mean over the pixels with usable ground truth only (finite, and ``> 0`` by
the DSEC convention unless told otherwise), never over all pixels. (The paper's public code
averages over all pixels, invalid ones included, which flatters sparse ground truth; our
figures are not comparable with numbers computed that way.)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from evstereo.errors import ShapeError

METRIC_KEYS = ("epe", "bad1", "bad3", "bad5", "d1")
_COUNT_KEYS = ("abs_error", "bad1", "bad3", "bad5", "d1", "n_valid", "n_nonfinite")


def _as_numpy(array: Any, name: str) -> np.ndarray:
    if hasattr(array, "detach"):  # torch.Tensor, without importing torch here
        array = array.detach().cpu().numpy()
    if not isinstance(array, np.ndarray):
        try:
            array = np.asarray(array)
        except (TypeError, ValueError) as exc:
            raise ShapeError(
                f"{name} must be an array or tensor, got {type(array).__name__}"
            ) from exc
    return array


def metric_counts(
    pred: Any,
    gt: Any,
    valid: Any = None,
    *,
    zero_is_invalid: bool = True,
    max_disp_px: float | None = None,
) -> dict[str, float]:
    """Sums behind :func:`stereo_metrics`, which add up over frames (see :class:`MetricsAccumulator`).

    Returns:
        ``abs_error`` (sum of |pred - gt| over valid pixels with a finite prediction), ``bad1``,
        ``bad3``, ``bad5``, ``d1`` (pixel counts), ``n_valid`` and ``n_nonfinite`` (valid
        pixels whose prediction is NaN or infinite; they count as bad everywhere).
    """
    pred = _as_numpy(pred, "pred")
    gt = _as_numpy(gt, "gt")
    if pred.shape != gt.shape:
        raise ShapeError(f"pred and gt must have one shape, got {pred.shape} and {gt.shape}")
    if not (np.issubdtype(pred.dtype, np.number) and np.issubdtype(gt.dtype, np.number)):
        raise ShapeError(f"pred and gt must be numeric, got dtypes {pred.dtype} and {gt.dtype}")
    pred = pred.astype(np.float64, copy=False)
    gt = gt.astype(np.float64, copy=False)
    mask = np.isfinite(gt)
    if valid is None:
        mask &= (gt > 0) if zero_is_invalid else (gt >= 0)
    else:
        valid = _as_numpy(valid, "valid")
        if valid.shape != gt.shape:
            raise ShapeError(f"valid must have gt's shape {gt.shape}, got {valid.shape}")
        mask &= valid.astype(bool)
    if max_disp_px is not None:
        mask &= gt < max_disp_px
    p, g = pred[mask], gt[mask]
    finite = np.isfinite(p)
    err = np.abs(p[finite] - g[finite])
    n_nonfinite = int((~finite).sum())
    return {
        "abs_error": float(err.sum()),
        "bad1": int((err > 1.0).sum()) + n_nonfinite,
        "bad3": int((err > 3.0).sum()) + n_nonfinite,
        "bad5": int((err > 5.0).sum()) + n_nonfinite,
        "d1": int(((err > 3.0) & (err > 0.05 * g[finite])).sum()) + n_nonfinite,
        "n_valid": int(mask.sum()),
        "n_nonfinite": n_nonfinite,
    }


def metrics_from_counts(counts: Mapping[str, float]) -> dict[str, float]:
    """Turn summed counts into ``epe``, ``bad1``, ``bad3``, ``bad5``, ``d1``, ``n_valid``.

    Rates are fractions in [0, 1]. With no valid pixel every metric is NaN. A non-finite
    prediction at a valid pixel makes ``epe`` NaN (it has no finite error) and counts as bad.
    """
    n = int(counts["n_valid"])
    out: dict[str, float] = {"n_valid": n, "n_nonfinite": int(counts["n_nonfinite"])}
    if n == 0:
        out.update({k: math.nan for k in METRIC_KEYS})
        return out
    out["epe"] = math.nan if counts["n_nonfinite"] else counts["abs_error"] / n
    for k in ("bad1", "bad3", "bad5", "d1"):
        out[k] = counts[k] / n
    return out


def stereo_metrics(
    pred: Any,
    gt: Any,
    valid: Any = None,
    *,
    zero_is_invalid: bool = True,
    max_disp_px: float | None = None,
) -> dict[str, float]:
    """EPE and bad-pixel rates of one prediction over its valid ground truth.

        V      = {x : gt(x) finite, gt(x) > 0 (or valid(x)), gt(x) < max_disp_px}
        epe    = (1 / |V|) sum_{x in V} |pred(x) - gt(x)|                  (pixels)
        badk   = |{x in V : |pred(x) - gt(x)| > k}| / |V|,  k = 1, 3, 5     (fractions)
        d1     = |{x in V : err > 3 and err > 0.05 gt(x)}| / |V|            (KITTI D1-all)

    Args:
        pred: predicted disparity in pixels, numpy array or torch tensor of any shape
            (``(H, W)``, ``(N, H, W)``, ``(N, 1, H, W)``...).
        gt: ground truth of ``pred``'s shape; NaN (or 0, see ``zero_is_invalid``) = missing.
        valid: optional bool mask of ``gt``'s shape; replaces the ``gt > 0`` rule (the
            finiteness rule always holds).
        zero_is_invalid: treat ``gt == 0`` as missing when ``valid`` is not given.
        max_disp_px: drop ground truth at or above this disparity.

    Returns:
        ``{"epe", "bad1", "bad3", "bad5", "d1", "n_valid", "n_nonfinite"}``; NaN metrics when
        ``n_valid`` is 0.

    Raises:
        ShapeError: shapes of ``pred``, ``gt``, ``valid`` differ, or non-numeric input.

    Examples:
        >>> m = stereo_metrics(np.array([1.0, 3.0, 9.0, 5.0]), np.array([1.0, 1.0, 4.0, np.nan]))
        >>> m["epe"], m["bad1"], m["n_valid"]
        (2.3333333333333335, 0.6666666666666666, 3)
    """
    return metrics_from_counts(
        metric_counts(pred, gt, valid, zero_is_invalid=zero_is_invalid, max_disp_px=max_disp_px)
    )


class MetricsAccumulator:
    """Sums metric counts over a dataset, overall and per sequence.

    ``update`` adds one frame; ``result`` gives ``overall`` (pixel-weighted over every valid
    pixel of the set), ``per_sequence`` (pixel-weighted within each sequence),
    ``sequence_mean`` (the plain mean of the per-sequence figures, ``n_valid`` summed) and
    ``frame_mean`` (the plain mean of the per-frame figures over frames with a valid pixel).

    Examples:
        >>> acc = MetricsAccumulator()
        >>> _ = acc.update(np.array([2.0, 2.0]), np.array([1.0, 1.0]), sequence="a")
        >>> _ = acc.update(np.array([1.0]), np.array([1.0]), sequence="b")
        >>> r = acc.result()
        >>> round(r["overall"]["epe"], 4), r["sequence_mean"]["epe"]
        (0.6667, 0.5)
    """

    def __init__(self, *, zero_is_invalid: bool = True, max_disp_px: float | None = None) -> None:
        self.zero_is_invalid = zero_is_invalid
        self.max_disp_px = max_disp_px
        self._sequences: dict[str, dict[str, float]] = {}
        self._frames: list[dict[str, float]] = []

    def update(self, pred: Any, gt: Any, valid: Any = None, *, sequence: str = "all") -> dict:
        """Add one frame; returns that frame's :func:`stereo_metrics`."""
        counts = metric_counts(
            pred, gt, valid, zero_is_invalid=self.zero_is_invalid, max_disp_px=self.max_disp_px
        )
        total = self._sequences.setdefault(str(sequence), dict.fromkeys(_COUNT_KEYS, 0))
        for k in _COUNT_KEYS:
            total[k] += counts[k]
        frame = metrics_from_counts(counts)
        self._frames.append(frame)
        return frame

    def result(self) -> dict[str, Any]:
        """``{"overall", "per_sequence", "sequence_mean", "frame_mean", "n_frames"}``."""
        overall = dict.fromkeys(_COUNT_KEYS, 0)
        for counts in self._sequences.values():
            for k in _COUNT_KEYS:
                overall[k] += counts[k]
        per_sequence = {name: metrics_from_counts(c) for name, c in self._sequences.items()}
        return {
            "overall": metrics_from_counts(overall),
            "per_sequence": per_sequence,
            "sequence_mean": _plain_mean(list(per_sequence.values())),
            "frame_mean": _plain_mean(self._frames),
            "n_frames": len(self._frames),
        }


def _plain_mean(rows: list[dict[str, float]]) -> dict[str, float]:
    kept = [r for r in rows if r["n_valid"] > 0]
    out: dict[str, float] = {
        "n_valid": sum(r["n_valid"] for r in rows),
        "n_nonfinite": sum(r["n_nonfinite"] for r in rows),
    }
    for k in METRIC_KEYS:
        out[k] = float(np.mean([r[k] for r in kept])) if kept else math.nan
    return out


def accumulate(
    samples: Iterable[tuple[Any, Any] | tuple[Any, Any, Any] | tuple[Any, Any, Any, str]],
    *,
    zero_is_invalid: bool = True,
    max_disp_px: float | None = None,
) -> dict[str, Any]:
    """Metrics of a dataset from ``(pred, gt)``, ``(pred, gt, valid)`` or ``(pred, gt, valid,
    sequence)`` tuples; returns :meth:`MetricsAccumulator.result`.

    Examples:
        >>> accumulate([(np.ones(4), np.full(4, 3.0))])["overall"]["epe"]
        2.0
    """
    acc = MetricsAccumulator(zero_is_invalid=zero_is_invalid, max_disp_px=max_disp_px)
    for k, sample in enumerate(samples):
        if not 2 <= len(sample) <= 4:
            raise ShapeError(
                f"sample {k} must be (pred, gt[, valid[, sequence]]), got {len(sample)} items"
            )
        pred, gt, *rest = sample
        valid = rest[0] if rest else None
        sequence = rest[1] if len(rest) > 1 else "all"
        acc.update(pred, gt, valid, sequence=sequence)
    return acc.result()
