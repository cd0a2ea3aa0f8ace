"""The real-image benchmark as a figure: each case's EPE, row beside row, one panel per scene.

:func:`plot_cases` reads the rows of ``real.json`` (:func:`evstereo.eval.real_benchmark.
run_real_benchmark`) and draws, for every scene and size, grouped bars of the chosen rows' EPE
per motion and sensor preset, so that where a model beats the floors (and where not) shows at a
glance.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from evstereo.errors import ConfigError
from evstereo.fileio import atomic_path

DEFAULT_ROWS = (
    "default",
    "default+guided",
    "adapted",
    "adapted+guided",
    "sgbm-voxel",
    "edge-sgbm",
    "constant",
)
"""The rows drawn by default: the shipped model, its guided and adapted forms, and the floors."""


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_cases(
    rows: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    models: Sequence[str] = DEFAULT_ROWS,
    dpi: int = 110,
) -> Path:
    """Write the per-case EPE bars of ``models`` (those present in ``rows``) to ``path`` (PNG,
    atomically).

    Args:
        rows: ``real.json`` rows: ``model``, ``case`` (``scene/motion/preset/HxW``), ``epe``.
        path: the PNG to write.
        models: the rows to draw, in this order (absent ones are skipped).
        dpi: resolution.

    Returns:
        ``path``.

    Raises:
        ConfigError: none of ``models`` is in ``rows``.
    """
    present = [m for m in models if any(r["model"] == m for r in rows)]
    if not present:
        raise ConfigError(f"none of the rows {list(models)} is in the benchmark's results")
    epe: dict[tuple[str, str], float] = {(r["model"], r["case"]): float(r["epe"]) for r in rows}
    groups: dict[str, list[str]] = {}  # "scene HxW" -> "motion/preset" labels, in order
    for r in rows:
        scene, motion, preset, size = r["case"].split("/")
        labels = groups.setdefault(f"{scene} {size}", [])
        if f"{motion}/{preset}" not in labels:
            labels.append(f"{motion}/{preset}")
    plt = _pyplot()
    fig, axes = plt.subplots(
        len(groups), 1, figsize=(10, 2.6 * len(groups)), squeeze=False, sharey=False
    )
    width = 0.8 / len(present)
    colours = plt.get_cmap("tab10")
    try:
        for ax, (group, labels) in zip(axes[:, 0], groups.items(), strict=True):
            scene, size = group.split(" ")
            x = np.arange(len(labels))
            for i, model in enumerate(present):
                heights = [epe.get((model, f"{scene}/{label}/{size}"), np.nan) for label in labels]
                ax.bar(x + (i - (len(present) - 1) / 2) * width, heights, width,
                       label=model, color=colours(i))  # fmt: skip
            ax.set_xticks(x, labels, fontsize=8)
            ax.set_ylabel("EPE (px)")
            ax.set_title(group, fontsize=10)
            ax.grid(axis="y", alpha=0.3)
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, ncol=len(present), fontsize=8, loc="upper center")
        fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / fig.get_figheight()))
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return path


__all__ = ["DEFAULT_ROWS", "plot_cases"]
