"""What a run reports: ``metrics.jsonl`` (always), TensorBoard scalars (when installed) and a
progress bar with the loss and steps per second.

Only rank 0 logs. ``metrics.jsonl`` holds one JSON object per line, ``{"step", "kind", ...}``
with ``kind`` ``"train"`` or ``"val"``; it is appended and flushed line by line (a log, not a
finished file), and rewritten atomically on resume without the lines after the checkpoint's
step, so a resumed run's log reads as one run's. For the same reason a resumed run's
TensorBoard writer purges the events after the checkpoint's step (``purge_step``): the steps a
killed run logged past its last checkpoint are not shown twice.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from evstereo.fileio import write_text_atomic

METRICS_NAME = "metrics.jsonl"


def truncate_metrics(path: str | Path, last_step: int) -> None:
    """Keep only the lines of a ``metrics.jsonl`` with ``step <= last_step`` (atomically);
    lines that do not parse (a crash mid-write) are dropped."""
    path = Path(path)
    if not path.is_file():
        return
    kept = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(record, dict) and int(record.get("step", -1)) <= last_step:
            kept.append(line)
    write_text_atomic(path, "".join(f"{line}\n" for line in kept))


def read_metrics(path: str | Path) -> list[dict[str, Any]]:
    """The records of a ``metrics.jsonl`` file, in order."""
    return [
        json.loads(line)
        for line in Path(path).read_text(encoding="utf-8").splitlines()
        if line.strip()
    ]


def _plain(value: Any) -> Any:
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


class MetricsLogger:
    """Writes scalars to ``<run>/metrics.jsonl`` and, when possible, TensorBoard.

    Args:
        run_dir: the run folder.
        tensorboard_dir: TensorBoard event folder, or ``None`` for none.
        enabled: false on ranks other than 0 (every call is then a no-op).
        resume_step: the checkpoint's step when the run resumes (None for a fresh start):
            TensorBoard drops what the folder holds for the steps after it.
    """

    def __init__(
        self,
        run_dir: str | Path,
        *,
        tensorboard_dir: str | Path | None,
        enabled: bool = True,
        resume_step: int | None = None,
    ) -> None:
        self.enabled = enabled
        self.path = Path(run_dir) / METRICS_NAME
        self._file = None
        self._writer = None
        if not enabled:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("a", encoding="utf-8")
        if tensorboard_dir is not None:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:  # tensorboard not installed: metrics.jsonl only
                SummaryWriter = None  # noqa: N806
            if SummaryWriter is not None:
                purge = None if resume_step is None else int(resume_step) + 1
                self._writer = SummaryWriter(log_dir=str(tensorboard_dir), purge_step=purge)

    @property
    def tensorboard(self) -> bool:
        """Whether TensorBoard scalars are being written."""
        return self._writer is not None

    def log(self, step: int, kind: str, values: Mapping[str, Any]) -> None:
        """Record ``values`` (numbers or 0-d tensors) at ``step`` under ``kind``."""
        if not self.enabled:
            return
        record = {"step": int(step), "kind": kind, **{k: _plain(v) for k, v in values.items()}}
        assert self._file is not None
        self._file.write(json.dumps(record) + "\n")
        self._file.flush()
        if self._writer is not None:
            for key, value in values.items():
                value = _plain(value)
                if isinstance(value, (int, float)) and not isinstance(value, bool):
                    self._writer.add_scalar(f"{kind}/{key}", value, step)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        if self._writer is not None:
            self._writer.flush()
            self._writer.close()
            self._writer = None


class TrainProgress:
    """A rich progress bar of the steps with the latest loss and steps per second (stderr,
    only on a terminal and when ``enabled``)."""

    def __init__(self, total: int, start: int, *, description: str, enabled: bool) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        from evstereo.progress import progress_enabled

        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("loss {task.fields[loss]}"),
            TextColumn("{task.fields[rate]} steps/s"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            disable=not (enabled and progress_enabled()),
        )
        self._task = self._progress.add_task(
            description, total=total, completed=start, loss="-", rate="-"
        )
        self._t0 = time.perf_counter()
        self._done = 0

    def __enter__(self) -> TrainProgress:
        self._progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._progress.stop()

    def advance(self, loss: float) -> float:
        """One step done with ``loss``; returns the steps per second of this session."""
        self._done += 1
        rate = self._done / max(time.perf_counter() - self._t0, 1e-9)
        self._progress.update(self._task, advance=1, loss=f"{loss:.4f}", rate=f"{rate:.2f}")
        return rate
