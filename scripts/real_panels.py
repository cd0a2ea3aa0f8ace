"""Pictures of the real-image benchmark: one case per scene, every row's disparity beside the truth.

For each scene (cones, teddy, tsukuba at the benchmark's smaller scale, the ``pan`` motion and
the ``clean`` preset: the same cases, seeds and events as ``scripts/results_real.py``) the
figure shows the real left image, the ground truth and the disparity of ``default``,
``default+guided``, ``sgbm-voxel`` and ``edge-sgbm``, one colour scale per scene, each titled
with its EPE over the valid ground truth. Nothing here chooses anything.

Writes ``docs/images/real/panels.png``.

    uv run python scripts/real_panels.py --data DIR
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402

from evstereo.eval.real_benchmark import build_matchers, case_metrics  # noqa: E402
from evstereo.eval.real_cases import DEFAULT_SCALES, build_case  # noqa: E402
from evstereo.fileio import atomic_path  # noqa: E402

ROWS = ("default", "default+guided", "sgbm-voxel", "edge-sgbm")
MOTION, PRESET = "pan", "clean"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="a folder of Middlebury scenes")
    parser.add_argument(
        "--out", type=Path, default=ROOT / "docs" / "images" / "real" / "panels.png"
    )
    args = parser.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = [s for s in DEFAULT_SCALES if (args.data / s).is_dir()]
    if not scenes:
        parser.error(f"{args.data} holds none of the scenes {list(DEFAULT_SCALES)}")
    matchers = build_matchers(list(ROWS))
    columns = 2 + len(ROWS)
    fig, axes = plt.subplots(
        len(scenes), columns, figsize=(2.1 * columns, 2.0 * len(scenes)), squeeze=False
    )
    for ax_row, scene in zip(axes, scenes, strict=True):
        case = build_case(args.data / scene, MOTION, PRESET, min(DEFAULT_SCALES[scene]))
        truth = np.where(case.pair.disparity_left > 0, case.pair.disparity_left, np.nan)
        top = float(np.nanmax(truth))
        ax_row[0].imshow(case.left)
        ax_row[0].set_title(f"{scene.split('-')[-1]} {case.left.shape[0]}x{case.left.shape[1]}",
                            fontsize=8)  # fmt: skip
        ax_row[1].imshow(truth, cmap="magma", vmin=0, vmax=top)
        ax_row[1].set_title("ground truth", fontsize=8)
        for ax, name in zip(ax_row[2:], ROWS, strict=True):
            d = matchers[name].disparity(case.left, case.events, t_end_us=case.t_end_us)
            ax.imshow(d, cmap="magma", vmin=0, vmax=top)
            ax.set_title(f"{name}: {case_metrics(d, truth)['epe']:.2f} px", fontsize=8)
        for ax in ax_row:
            ax.set_axis_off()
    fig.suptitle(
        f"real left image and truth; right events simulated from the real right image "
        f"({MOTION}, {PRESET} sensor)",
        fontsize=9,
    )
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
