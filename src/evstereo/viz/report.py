"""A self-contained HTML report: titled figures and a metrics table, written atomically."""

from __future__ import annotations

import html
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from evstereo.fileio import write_text_atomic


@dataclass(frozen=True)
class Figure:
    """One picture of a report: a PNG path (relative to the report) with a caption."""

    title: str
    path: str
    caption: str = ""
    wide: bool = False


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
.grid { display: flex; flex-wrap: wrap; gap: 1em; }
figure { margin: 0; width: 16em; }
figure.wide { width: 33em; }
figure img { width: 100%; image-rendering: pixelated; border: 1px solid #ccc; }
figcaption { font-size: 0.85em; color: #555; }
table { border-collapse: collapse; margin-top: 0.5em; }
td, th { border: 1px solid #ccc; padding: 0.25em 0.7em; text-align: left; }
p.note { font-size: 0.9em; color: #555; }
"""


def write_report(
    path: str | os.PathLike[str],
    title: str,
    figures: Sequence[Figure],
    metrics: Sequence[Mapping[str, object]] = (),
    notes: Sequence[str] = (),
) -> Path:
    """Write an HTML page with ``figures`` in a grid and ``metrics`` as a table.

    Args:
        path: the ``.html`` file; image paths are relative to its folder.
        title: page title.
        figures: pictures, in order.
        metrics: table rows, each a mapping of column name to value (the first row's keys
            give the columns).
        notes: paragraphs under the table.

    Returns:
        ``path`` as a Path.
    """
    esc = html.escape
    parts = [
        "<!doctype html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{esc(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{esc(title)}</h1>",
        '<div class="grid">',
    ]
    for fig in figures:
        css = ' class="wide"' if fig.wide else ""
        parts.append(
            f"<figure{css}>"
            f'<img src="{esc(fig.path)}" alt="{esc(fig.title)}">'
            f"<figcaption><b>{esc(fig.title)}</b>"
            + (f"<br>{esc(fig.caption)}" if fig.caption else "")
            + "</figcaption></figure>"
        )
    parts.append("</div>")
    if metrics:
        columns = list(metrics[0])
        parts.append("<h2>Metrics</h2><table><tr>")
        parts += [f"<th>{esc(str(c))}</th>" for c in columns]
        parts.append("</tr>")
        for row in metrics:
            cells = "".join(f"<td>{esc(_format(row.get(c, '')))}</td>" for c in columns)
            parts.append(f"<tr>{cells}</tr>")
        parts.append("</table>")
    parts += [f'<p class="note">{esc(note)}</p>' for note in notes]
    parts.append("</body></html>")
    return write_text_atomic(path, "\n".join(parts) + "\n")


def _format(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)
