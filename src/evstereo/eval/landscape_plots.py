"""Figures of loss landscapes (:mod:`evstereo.eval.landscape`): curves and heat maps as PNG.

Every curve and heat map is drawn normalised to ``[0, 1]`` (``(V - min V) / (max V - min V)``)
so that losses of different units share one axis; the raw values are in the JSON beside.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from evstereo.eval.landscape import Landscape, summarize
from evstereo.fileio import atomic_path

LOSS_LABELS = {
    "l1": "L1",
    "l1_grad": "L1 of gradients",
    "ssim": "SSIM",
    "ssim_grad": "SSIM of gradients (1 scale)",
    "ssim_grad_ms": "SSIM of gradients (recipe scales)",
    "census": "census",
    "zncc": "ZNCC",
}
"""Loss name -> its label in figures and tables."""


def _normalised(values: np.ndarray) -> np.ndarray:
    span = float(values.max() - values.min())
    return (values - values.min()) / span if span > 0 else np.zeros_like(values)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | Path, dpi: int, title: str, title_size: int) -> Path:
    """Title, lay out, write ``fig`` as PNG (atomically) and close it."""
    plt = _pyplot()
    try:
        if title:
            fig.suptitle(title, fontsize=title_size)
        fig.tight_layout()
        path = Path(path)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi)
        return path
    finally:
        plt.close(fig)


def plot_curves(
    landscapes: Mapping[str, Mapping[str, Landscape]],
    path: str | Path,
    *,
    title: str = "",
    dpi: int = 80,
) -> Path:
    """One panel per loss, one normalised curve ``V(dx, 0)`` per right input, a dot at each
    curve's minimum; written as PNG (atomically).

    Args:
        landscapes: right input -> loss -> :class:`Landscape` (every input the same losses).
        path: the PNG to write.
        title: the figure's title.
    """
    plt = _pyplot()
    inputs = list(landscapes)
    losses = list(next(iter(landscapes.values())))
    cols = min(4, len(losses))
    rows = -(-len(losses) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows), squeeze=False)
    for k, loss in enumerate(losses):
        ax = axes[k // cols][k % cols]
        for name in inputs:
            land = landscapes[name][loss]
            (line,) = ax.plot(land.x_px, _normalised(land.curve), label=name, lw=1.2)
            s = summarize(land)
            ax.plot([s.argmin_x_px], [0.0], "o", ms=4, color=line.get_color())
        ax.axvline(0.0, color="0.5", lw=0.8, ls="--")
        ax.set_title(LOSS_LABELS.get(loss, loss), fontsize=9)
        ax.set_xlabel("shift dx (px)", fontsize=8)
        ax.tick_params(labelsize=7)
    for k in range(len(losses), rows * cols):
        axes[k // cols][k % cols].axis("off")
    axes[0][0].legend(fontsize=7, loc="upper center")
    return _save(fig, path, dpi, title, 10)


def plot_heatmaps(
    landscapes: Mapping[str, Mapping[str, Landscape]],
    path: str | Path,
    *,
    title: str = "",
    dpi: int = 80,
) -> Path:
    """A grid of normalised heat maps ``V(dx, dy)``: one row per right input, one column per
    loss, a cross at the minimum; written as PNG (atomically)."""
    plt = _pyplot()
    inputs = list(landscapes)
    losses = list(next(iter(landscapes.values())))
    fig, axes = plt.subplots(
        len(inputs),
        len(losses),
        figsize=(1.9 * len(losses), 1.3 * len(inputs) + 0.6),
        squeeze=False,
    )
    for i, name in enumerate(inputs):
        for j, loss in enumerate(losses):
            land = landscapes[name][loss]
            ax = axes[i][j]
            x, y = land.heat_x_px, land.y_px
            half_x = (x[1] - x[0]) / 2 if len(x) > 1 else 0.5
            half_y = (y[1] - y[0]) / 2 if len(y) > 1 else 0.5
            extent = (x[0] - half_x, x[-1] + half_x, y[-1] + half_y, y[0] - half_y)
            ax.imshow(_normalised(land.heat), cmap="viridis", extent=extent, aspect="auto")
            row, col = np.unravel_index(int(np.argmin(land.heat)), land.heat.shape)
            ax.plot([x[col]], [y[row]], "x", color="red", ms=5)
            ax.tick_params(labelsize=6)
            if i == 0:
                ax.set_title(LOSS_LABELS.get(loss, loss), fontsize=7)
            if j == 0:
                ax.set_ylabel(f"{name}\ndy (px)", fontsize=7)
            if i == len(inputs) - 1:
                ax.set_xlabel("dx (px)", fontsize=7)
    return _save(fig, path, dpi, title, 9)


def write_study(
    out_dir: str | Path,
    landscapes: Mapping[str, Mapping[str, Landscape]],
    meta: Mapping[str, object],
    *,
    title: str = "",
) -> dict[str, Path]:
    """Write a study into ``out_dir``: ``landscape.json`` (``meta``, the grid and, per right
    input and loss, the summary, curve and heat map of :func:`~evstereo.eval.landscape.study_record`),
    ``curves.png`` and ``heatmaps.png``; every file atomically.

    Returns:
        ``{"json", "curves", "heatmaps"}`` -> the paths written.
    """
    import json

    from evstereo.eval.landscape import study_record
    from evstereo.fileio import write_text_atomic

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    first = next(iter(next(iter(landscapes.values())).values()))
    record = {
        **meta,
        "grid": {
            "x_px": [float(v) for v in first.x_px],
            "heat_x_px": [float(v) for v in first.heat_x_px],
            "y_px": [float(v) for v in first.y_px],
        },
        "inputs": study_record(landscapes),
    }
    paths = {
        "json": write_text_atomic(out / "landscape.json", json.dumps(record, indent=1) + "\n"),
        "curves": plot_curves(landscapes, out / "curves.png", title=title),
        "heatmaps": plot_heatmaps(landscapes, out / "heatmaps.png", title=title),
    }
    return paths
