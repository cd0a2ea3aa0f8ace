"""Progress display for long loops (rich), quiet when output is not a terminal or disabled."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

T = TypeVar("T")


def progress_enabled() -> bool:
    """False when ``EVSTEREO_NO_PROGRESS`` is set or stderr is not a terminal."""
    if os.environ.get("EVSTEREO_NO_PROGRESS"):
        return False
    return sys.stderr.isatty()


def make_progress(*, transient: bool = False) -> Progress:
    """A rich Progress with description, bar, count, elapsed and remaining time, on stderr."""
    from rich.console import Console

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=transient,
        disable=not progress_enabled(),
    )


def track(items: Iterable[T], description: str, total: int | None = None) -> Iterator[T]:
    """Iterate over ``items`` with a progress bar (like ``rich.progress.track``, on stderr).

    Examples:
        >>> list(track(range(3), "counting"))
        [0, 1, 2]
    """
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    with make_progress() as progress:
        task = progress.add_task(description, total=total)
        for item in items:
            yield item
            progress.advance(task)
