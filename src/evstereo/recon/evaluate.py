"""Evaluation of reconstructors against the ground-truth right gray frames of synthetic data.

Two ways to run a reconstructor over a sequence:

- ``stream`` (default): from the initial state over the whole stream, one window between
  consecutive frame times (:meth:`~evstereo.recon.Reconstructor.reconstruct`), the
  reconstructor's intended use;
- ``window_ms`` given: every frame from a fresh state with only the events of the
  ``window_ms`` before it (how the stereo trainer feeds a reconstructor, one window per sample);
  with ``history=K`` as well, the ``K`` windows of that length before it first (the stereo
  trainer's ``data.recon_history``).

Metrics per frame, averaged over all frames (and per sequence):

- ``ssim``: mean SSIM (11x11 Gaussian window, sigma 1.5, :func:`evstereo.losses.ssim.ssim`) of
  the output against the ground truth, both in [0, 1]; ``mse``: mean squared error.
- ``ssim_affine``, ``mse_affine``: the same after fitting ``a * output + b`` to the ground truth
  per frame by least squares (then clipped to [0, 1]). Events only carry log-intensity
  *changes*, so a reconstruction is known up to a global scale and offset; the affine figures
  measure structure without that ambiguity.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from evstereo.errors import ConfigError, ShapeError
from evstereo.events.representations import voxel_windows
from evstereo.losses.ssim import ssim
from evstereo.progress import track
from evstereo.recon.base import Reconstructor
from evstereo.recon.data import ReconSequence, load_sequences, window_voxel
from evstereo.recon.registry import build, from_config, known_reconstructors
from evstereo.recon.weights import load_weights

METRIC_KEYS = ("ssim", "mse", "ssim_affine", "mse_affine")


def affine_fit(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``clip(a * pred + b, 0, 1)`` with ``a, b`` the least-squares fit to ``target`` per frame.

    Args:
        pred, target: ``(T, H, W)`` float arrays.

    Returns:
        ``(T, H, W)`` float32. A constant frame is fitted by its offset alone.

    Examples:
        >>> p = np.linspace(0, 1, 12, dtype=np.float32).reshape(1, 3, 4)
        >>> bool(np.allclose(affine_fit(p, 0.5 * p + 0.2), 0.5 * p + 0.2, atol=1e-6))
        True
    """
    if pred.shape != target.shape or pred.ndim != 3:
        raise ShapeError(
            f"affine_fit needs two (T, H, W) arrays of one shape, got {pred.shape} and "
            f"{target.shape}"
        )
    p = pred.reshape(len(pred), -1).astype(np.float64)
    g = target.reshape(len(target), -1).astype(np.float64)
    pc = p - p.mean(axis=1, keepdims=True)
    gc = g - g.mean(axis=1, keepdims=True)
    var = (pc * pc).mean(axis=1, keepdims=True)
    a = np.where(var > 1e-12, (pc * gc).mean(axis=1, keepdims=True) / np.maximum(var, 1e-12), 0)
    fitted = g.mean(axis=1, keepdims=True) + a * pc
    return np.clip(fitted, 0.0, 1.0).reshape(pred.shape).astype(np.float32)


def frame_metrics(pred: np.ndarray, target: np.ndarray) -> dict[str, np.ndarray]:
    """Per-frame metrics of ``pred`` against ``target``.

    Args:
        pred, target: ``(T, H, W)`` float32 in [0, 1].

    Returns:
        ``{"ssim", "mse", "ssim_affine", "mse_affine"}``, each ``(T,)`` float64.
    """
    if pred.shape != target.shape or pred.ndim != 3:
        raise ShapeError(
            f"frame_metrics needs two (T, H, W) arrays of one shape, got {pred.shape} and "
            f"{target.shape}"
        )
    fitted = affine_fit(pred, target)
    g = torch.from_numpy(np.ascontiguousarray(target, dtype=np.float32))[:, None]
    out = {}
    for suffix, image in (("", pred), ("_affine", fitted)):
        x = torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32))[:, None]
        out[f"ssim{suffix}"] = ssim(x, g).mean(dim=(1, 2, 3)).double().numpy()
        out[f"mse{suffix}"] = ((x - g) ** 2).mean(dim=(1, 2, 3)).double().numpy()
    return out


def reconstruct_sequence(
    reconstructor: Reconstructor,
    sequence: ReconSequence,
    *,
    window_ms: float | None = None,
    history: int = 0,
) -> np.ndarray:
    """The ``(T, H, W)`` float32 reconstruction of every target frame of ``sequence``.

    Raises:
        ConfigError: ``history`` without ``window_ms``, or below 0.
    """
    times = sequence.frame_t_us
    if history < 0 or (history and window_ms is None):
        raise ConfigError(f"history {history} needs a window_ms and must be >= 0")
    if window_ms is None:
        return reconstructor.reconstruct(sequence.events, times)
    window_us = round(window_ms * 1e3)
    frames = []
    for t in times:
        if history == 0:  # the frame's own window, clipped at the stream's start
            t0 = max(0, int(t) - window_us)
            reconstructor.reset()
            voxel = torch.from_numpy(
                window_voxel(sequence.events, t0, int(t), reconstructor.num_bins)
            )
            image = reconstructor.step(voxel, duration_us=float(t - t0))
        else:  # oldest first; windows before the stream's start are empty
            voxels = voxel_windows(
                sequence.events, int(t), window_us, history + 1, reconstructor.num_bins
            )
            image = reconstructor.run_windows(
                torch.from_numpy(voxels)[None], duration_us=float(window_us)
            )
        frames.append(image[0, 0].cpu().numpy())
    reconstructor.reset()
    return np.stack(frames).astype(np.float32)


def evaluate_sequences(
    reconstructor: Reconstructor,
    sequences: list[ReconSequence],
    *,
    window_ms: float | None = None,
    history: int = 0,
    progress: bool = False,
) -> dict[str, Any]:
    """Metrics of ``reconstructor`` over ``sequences`` (see the module docstring).

    Returns:
        ``{"ssim", "mse", "ssim_affine", "mse_affine"}`` means over all frames, plus
        ``"frames"`` (count), ``"sequences"`` (count), ``"mode"`` and ``"per_sequence"``
        (a list of ``{"name", "frames", <metrics>}``).
    """
    items = track(sequences, f"evaluating {reconstructor.name}") if progress else sequences
    per_sequence, all_frames = [], {k: [] for k in METRIC_KEYS}
    for seq in items:
        pred = reconstruct_sequence(reconstructor, seq, window_ms=window_ms, history=history)
        metrics = frame_metrics(pred, seq.targets)
        for key in METRIC_KEYS:
            all_frames[key].append(metrics[key])
        per_sequence.append(
            {
                "name": seq.name,
                "frames": int(len(pred)),
                **{k: round(float(metrics[k].mean()), 5) for k in METRIC_KEYS},
            }
        )
    summary: dict[str, Any] = {
        k: round(float(np.concatenate(all_frames[k]).mean()), 5) for k in METRIC_KEYS
    }
    summary["frames"] = int(sum(p["frames"] for p in per_sequence))
    summary["sequences"] = len(per_sequence)
    summary["mode"] = "stream" if window_ms is None else f"window_{window_ms:g}ms"
    if history:
        summary["mode"] += f"_history{history}"
    summary["per_sequence"] = per_sequence
    return summary


def resolve_reconstructor(
    model: str, *, device: str = "cpu", precision: str = "float32"
) -> Reconstructor:
    """A reconstructor from a registry name (shipped weights) or a ``.safetensors`` path, run
    in ``precision`` (``"float32"`` or ``"bfloat16"``; the filter ignores it)."""
    if model in known_reconstructors():
        return build(model, pretrained=True, device=device, precision=precision)
    path = Path(model)
    if path.suffix == ".safetensors" or path.is_file():
        net = load_weights(path)
        return from_config(net.config, weights=path, device=device, precision=precision)
    raise ConfigError(
        f"unknown model {model!r}: give one of {', '.join(known_reconstructors())} or a .safetensors file"
    )


def evaluate(
    model: str | Reconstructor,
    data: str | Path | list[str | Path],
    *,
    window_ms: float | None = None,
    history: int = 0,
    max_sequences: int | None = None,
    progress: bool = False,
    precision: str = "float32",
) -> dict[str, Any]:
    """Evaluate a reconstructor (name, weights path or object) on a synthetic data set folder.

    ``precision`` applies to a model given by name or path (see :func:`resolve_reconstructor`).

    Returns:
        :func:`evaluate_sequences`'s summary with ``"model"`` and ``"data"`` added.
    """
    reconstructor = (
        resolve_reconstructor(model, precision=precision) if isinstance(model, str) else model
    )
    sequences = load_sequences(data, limit=max_sequences)
    summary = evaluate_sequences(
        reconstructor, sequences, window_ms=window_ms, history=history, progress=progress
    )
    data_list = [str(d) for d in data] if isinstance(data, list) else str(data)
    return {
        "model": str(model if isinstance(model, str) else model.name),
        "precision": getattr(reconstructor, "precision", "float32"),
        "data": data_list,
        **summary,
    }
