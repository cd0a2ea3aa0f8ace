"""The README's pictures: the panels of `evstereo demo` (default model, seed 0) as one sheet.

    uv run python scripts/make_demo_images.py

Writes ``docs/images/demo/panels.png`` (left frame, right events, reconstruction, predicted and
ground-truth disparity, events before and after alignment, blurred frame, deblurred with the
events aligned by the predicted and by the true disparity, sharp frame) and
``docs/images/demo/metrics.md`` (the report's metrics table).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from evstereo.demo import run_demo  # noqa: E402
from evstereo.fileio import write_text_atomic  # noqa: E402
from evstereo.viz import contact_sheet, read_png, save_png  # noqa: E402

PANELS = [
    "left", "events", "reconstruction", "disparity", "disparity_gt",
    "events_before", "events_after", "blurred", "deblurred", "deblurred_true", "sharp",
]  # fmt: skip
OUT = ROOT / "docs" / "images" / "demo"


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        result = run_demo(Path(tmp) / "demo", seed=0)
        images = [read_png(result.out_dir / f"{name}.png") for name in PANELS]
    save_png(OUT / "panels.png", contact_sheet(images, columns=6))
    columns = list(result.metrics[0])
    lines = [
        "| " + " | ".join(columns) + " |",
        "|" + "---|" * len(columns),
    ]
    for row in result.metrics:
        cells = [f"{v:.3f}" if isinstance(v, float) else str(v) for v in row.values()]
        lines.append("| " + " | ".join(cells) + " |")
    text = (
        "<!-- written by scripts/make_demo_images.py; do not edit -->\n"
        + "\n".join(lines)
        + f"\n\nPanels, left to right, top to bottom: {', '.join(PANELS)}.\n"
    )
    write_text_atomic(OUT / "metrics.md", text)
    print(f"wrote {OUT / 'panels.png'} and {OUT / 'metrics.md'} ({result.seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
