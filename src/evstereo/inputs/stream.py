"""The right input of consecutive frames of one event stream, with the reconstructor's state
carried from frame to frame.

A model with a reconstruction front end (``recon``, trained with ``K = inputs.recon_history``
earlier windows) reconstructs each frame from the initial state through ``K + 1`` windows
(:meth:`evstereo.inputs.RightInput.right_of_events`). Over a recording the frames follow each
other, and the windows of one frame are mostly those of the frame before. :class:`RightStream`
keeps the reconstructor's state instead and steps it only through the events since the previous
frame, as E2VID and FireNet run on a stream: the gap ``[t_prev, t)`` between two frames is cut
into ``n = ceil((t - t_prev) / window)`` windows of equal length (at most the model's window),
each one voxel grid (:func:`evstereo.events.to_voxel_grid`, normalised over exactly its span;
an empty one is zeros and still advances the state). The first frame, a frame after a gap longer
than the ``K + 1`` windows, and a frame at or before the previous one start again from the
initial state, through the ``K`` history windows, as the model was trained.

Its images differ from the per-frame ones: the state has seen the whole stream, not ``K``
windows. ``docs/results/streaming.md`` (``scripts/results_streaming.py``) measures what that
does to the disparity, and the cost it saves.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch

from evstereo.errors import ConfigError
from evstereo.inputs.front_end import checked_window

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.inputs.front_end import RightInput


class RightStream:
    """Step a ``recon`` front end through one event stream, frame after frame.

    Args:
        front_end: the model's front end (:attr:`evstereo.pipeline.StereoPipeline.front_end`);
            its right input must be a reconstruction.
        window_ms: the window; default the model card's.

    Attributes:
        steps: reconstructor steps taken so far (windows fed), for cost reports.
        restarts: frames that started from the initial state.

    Raises:
        ConfigError: a front end without a reconstructor, or a window that is not positive.
    """

    def __init__(self, front_end: RightInput, *, window_ms: float | None = None) -> None:
        if front_end.inputs.right != "recon" or front_end.reconstructor is None:
            raise ConfigError(
                f"a stream carries a reconstructor's state; this model's right input is "
                f"{front_end.inputs.describe()!r}"
            )
        window = float(front_end.inputs.window_ms if window_ms is None else window_ms)
        if window <= 0:
            raise ConfigError(f"window_ms must be > 0, got {window_ms}")
        self.front_end = front_end
        self.reconstructor = front_end.reconstructor
        self.window_us = round(window * 1e3)
        self.history = int(front_end.inputs.recon_history)
        self.span_us = self.window_us * (1 + self.history)
        self.steps = 0
        self.restarts = 0
        self._t_prev: int | None = None
        self._image: torch.Tensor | None = None

    def reset(self) -> None:
        """Forget the stream: the next frame starts from the initial state."""
        self.reconstructor.reset()
        self._t_prev = None
        self._image = None

    def windows_since(self, t_end_us: int) -> tuple[bool, list[tuple[int, int]]]:
        """``(restart, windows)``: the ``[a, b)`` windows, in microseconds, that the frame at
        ``t_end_us`` feeds, oldest first: the gap since the previous frame cut into equal
        parts, or, on a restart, the ``K + 1`` windows of the model's own front end."""
        t = int(t_end_us)
        if self._t_prev is None or not 0 < t - self._t_prev <= self.span_us:
            windows = [
                (t - j * self.window_us, t - (j - 1) * self.window_us)
                for j in range(self.history + 1, 0, -1)
            ]
            return True, windows
        gap = t - self._t_prev
        n = math.ceil(gap / self.window_us)
        edges = [self._t_prev + round(gap * i / n) for i in range(n + 1)]
        return False, list(zip(edges[:-1], edges[1:], strict=True))

    def right_at(self, events: Events, *, t_end_us: int) -> torch.Tensor:
        """The net's ``(1, 1, H, W)`` right input at ``t_end_us``.

        Args:
            events: the stream's events of at least ``[t_end - (K + 1) window, t_end)`` (what
                :meth:`evstereo.recording.FolderRecording.samples` yields for that span).
            t_end_us: the frame's time, microseconds (the window is half open).

        Raises:
            EmptyWindowError: no event in the frame's own window ``[t_end - window, t_end)``
                (the state has advanced all the same).
        """
        from evstereo.events import to_voxel_grid

        t = int(t_end_us)
        restart, windows = self.windows_since(t)
        if restart:
            self.reconstructor.reset()
            self.restarts += 1
        num_bins = self.front_end.inputs.num_bins
        for a, b in windows:
            grid = to_voxel_grid(
                events.window(a, b), num_bins, True, t_start_us=a, t_end_us=b, allow_empty=True
            )
            voxel = torch.from_numpy(grid)[None]
            self._image = self.reconstructor.step(voxel, duration_us=float(b - a))
            self.steps += 1
        self._t_prev = t
        checked_window(events, window_ms=self.window_us / 1e3, t_end_us=t)
        assert self._image is not None
        return self._image.to(self.front_end.device, torch.float32)
