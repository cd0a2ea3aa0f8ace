"""The right-view inputs a loss landscape is drawn for, from the right sensor's events.

Each is what a stereo model can be fed for the event camera: a reconstruction (FireNet, E2VID,
the high-pass filter; after ``history`` earlier windows, as ``data.recon_history`` does), the
voxel grid itself, or an event count image. All are ``(1, C, H, W)`` float32 on the right grid.

Examples:
    >>> windows, last, window_us = event_windows(events, t_end_us=50_000)  # doctest: +SKIP
    >>> inputs = right_inputs(windows, last, window_us=window_us, names=("voxel", "count"))  # doctest: +SKIP
    >>> inputs["voxel"].shape  # doctest: +SKIP
    torch.Size([1, 5, 260, 346])
"""

from __future__ import annotations

from collections.abc import Mapping, MutableMapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
import torch

from evstereo.errors import ConfigError, EmptyWindowError, ShapeError
from evstereo.eval.landscape import LOSSES, ShiftGrid, compute_landscapes
from evstereo.events import to_count_image, voxel_windows
from evstereo.recon import build

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.recon import Reconstructor

RECONSTRUCTIONS: tuple[str, ...] = ("firenet", "e2vid", "filter")
RIGHT_INPUTS: tuple[str, ...] = (*RECONSTRUCTIONS, "voxel", "count")
"""Known right inputs: the reconstructions, the voxel grid and the event count image."""

DEFAULT_RIGHT_INPUTS: tuple[str, ...] = ("firenet", "e2vid", "voxel", "count")
DEFAULT_HISTORY = 5
"""Earlier windows a recurrent reconstructor steps through before the frame's own (the
benchmark's FireNet and E2VID rows use 5)."""


def event_windows(
    events: Events,
    *,
    t_end_us: int | None = None,
    window_ms: float = 50.0,
    history: int = DEFAULT_HISTORY,
    num_bins: int = 5,
) -> tuple[torch.Tensor, Events, float]:
    """The voxel grids of the window ``[t_end - window, t_end)`` and the ``history`` windows
    before it, and that window's events.

    Returns:
        ``(windows, window_events, window_us)``: ``(history + 1, B, H, W)`` float32 voxel
        grids oldest first (normalised, empty windows zero), the last window's events, and its
        length in microseconds.

    Raises:
        ConfigError: a window length that is not positive or a negative history.
        EmptyWindowError: no event in the last window.
    """

    window_us = round(float(window_ms) * 1e3)
    if window_us <= 0 or history < 0:
        raise ConfigError(f"window_ms must be > 0 and history >= 0, got {window_ms}, {history}")
    if t_end_us is None:
        if len(events) == 0:
            raise EmptyWindowError("the event stream is empty; there is nothing to match")
        t_end_us = int(events.t[-1]) + 1
    last = events.window(int(t_end_us) - window_us, int(t_end_us))
    if len(last) == 0:
        raise EmptyWindowError(
            f"no events in the window [{int(t_end_us) - window_us}, {int(t_end_us)}) us "
            "(set --t-end-us / --window-ms)"
        )
    grids = voxel_windows(events, int(t_end_us), window_us, history + 1, num_bins)
    return torch.from_numpy(grids), last, float(window_us)


def count_image(window_events: Events, *, percentile: float = 99.0) -> torch.Tensor:
    """Events per pixel (both polarities) divided by the ``percentile`` of the non-zero
    counts and clipped to [0, 1].

    Returns:
        ``(1, 1, H, W)`` float32.
    """

    counts = to_count_image(window_events).sum(axis=0)
    nonzero = counts[counts > 0]
    scale = float(np.percentile(nonzero, percentile)) if nonzero.size else 1.0
    image = np.clip(counts / max(scale, 1.0), 0.0, 1.0).astype(np.float32)
    return torch.from_numpy(image)[None, None]


def right_inputs(
    windows: torch.Tensor,
    window_events: Events,
    *,
    window_us: float,
    names: Sequence[str] = DEFAULT_RIGHT_INPUTS,
    reconstructors: MutableMapping[str, Reconstructor] | None = None,
    device: str | torch.device = "cpu",
) -> dict[str, torch.Tensor]:
    """The right inputs ``names`` (:data:`RIGHT_INPUTS`) of one frame.

    Args:
        windows: ``(K + 1, B, H, W)`` voxel grids, oldest first, the frame's own window last
            (:func:`event_windows`); the reconstructions step through all of them, the voxel
            input is the last.
        window_events: the frame's own window's events (for the count image).
        window_us: each window's length, microseconds.
        names: which inputs.
        reconstructors: name -> reconstructor to use (the shipped weights are built and stored
            here for the names missing).
        device: where the reconstructions run.

    Returns:
        name -> ``(1, C, H, W)`` float32 on the CPU: ``C = B`` for the voxel grid, 1 otherwise.

    Raises:
        ConfigError: an unknown input name.
    """
    unknown = [name for name in names if name not in RIGHT_INPUTS]
    if unknown:
        raise ConfigError(f"unknown right inputs {unknown}; known: {list(RIGHT_INPUTS)}")
    cache: MutableMapping[str, Reconstructor] = {} if reconstructors is None else reconstructors
    out: dict[str, torch.Tensor] = {}
    for name in names:
        if name == "voxel":
            out[name] = windows[-1][None].float()
        elif name == "count":
            out[name] = count_image(window_events)
        else:
            if name not in cache:
                cache[name] = build(name, pretrained=True, device=device)
            image = cache[name].run_windows(windows[None].to(device), duration_us=window_us)
            out[name] = image.float().cpu()
    return out


def describe_inputs(names: Sequence[str], history: int) -> Mapping[str, str]:
    """name -> a one-line description, for reports."""
    text = {
        "firenet": f"the shipped FireNet reconstruction after {history} earlier windows",
        "e2vid": f"the shipped E2VID reconstruction after {history} earlier windows",
        "filter": "the non-learned high-pass filter reconstruction",
        "voxel": "the voxel grid (its channel mean: a signed event count)",
        "count": "the event count image (both polarities, divided by its 99th percentile)",
    }
    return {name: text.get(name, name) for name in names}


def _plane(d: np.ndarray | None) -> torch.Tensor | None:
    return None if d is None else torch.from_numpy(np.asarray(d, np.float32))[None, None]


LUMA_WEIGHTS = (0.299, 0.587, 0.114)
"""RGB -> luminance weights (ITU-R BT.601), the training data's."""


def left_tensor(image: np.ndarray) -> torch.Tensor:
    """``(H, W)`` or ``(H, W, 3)`` uint8, uint16 or float [0, 1] image -> ``(1, 1, H, W)``
    float32 luminance in [0, 1] (:data:`LUMA_WEIGHTS`).

    Raises:
        ShapeError: another shape or dtype, or non-finite values.
    """

    a = np.asarray(image)
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] != 3):
        raise ShapeError(f"the left image must be (H, W) or (H, W, 3), got shape {a.shape}")
    if a.dtype == np.uint8 or a.dtype == np.uint16:
        values = a.astype(np.float32) / float(np.iinfo(a.dtype).max)
    elif a.dtype.kind == "f" and np.all(np.isfinite(a)):
        values = np.clip(a.astype(np.float32), 0.0, 1.0)
    else:
        raise ShapeError(f"the left image must be uint8, uint16 or finite float, got {a.dtype}")
    if values.ndim == 3:
        values = values @ np.asarray(LUMA_WEIGHTS, np.float32)
    return torch.from_numpy(np.ascontiguousarray(values, np.float32))[None, None]


def study_recording(
    left: np.ndarray,
    events: Events,
    *,
    disparity_left: np.ndarray | None = None,
    disparity_right: np.ndarray | None = None,
    pipeline=None,
    names: Sequence[str] = DEFAULT_RIGHT_INPUTS,
    t_end_us: int | None = None,
    window_ms: float | None = None,
    history: int = DEFAULT_HISTORY,
    grid=None,
    losses: Sequence[str] | None = None,
    progress=None,
    device: str | torch.device = "cpu",
) -> tuple[dict, dict[str, object]]:
    """The landscapes of one rectified recording for each right input.

    The reference disparity is ``disparity_left`` (ground truth, NaN unknown; with
    ``disparity_right`` for the occlusion mask) where given, else the prediction of
    ``pipeline`` (:class:`~evstereo.pipeline.StereoPipeline`; both its views, so the left-right
    check applies). The input name ``"model"`` is the pipeline's own right input.

    Args:
        left: ``(H, W)`` or ``(H, W, 3)`` left image.
        events: the right sensor's events on the same ``H`` x ``W`` grid.
        names: right inputs (:data:`RIGHT_INPUTS` and ``"model"``).
        t_end_us, window_ms: the window (default: after the last event; the model card's
            length, else 50 ms).
        history: earlier windows for the reconstructions.
        grid: a :class:`~evstereo.eval.landscape.ShiftGrid`.
        losses: loss names (default all).
        progress: advanced once per row of each input
            (:func:`~evstereo.eval.landscape.rows_to_compute` rows per input).
        device: where the reconstructions run (the losses run on the CPU).

    Returns:
        ``(landscapes, reference)``: input -> loss -> Landscape, and a description of the
        reference (``{"kind": "ground truth" | "model", ...}``).

    Raises:
        ConfigError: neither a disparity nor a pipeline, ``"model"`` without a pipeline, or
            an unknown input.
        ShapeError: the image, the events and the disparity are not on one grid.
    """

    image = np.asarray(left)
    H, W = image.shape[:2]
    if (events.height, events.width) != (H, W):
        raise ShapeError(
            f"the left image is {H}x{W} but the event sensor is {events.height}x{events.width}; "
            "rectify the pair to one grid first (`evstereo rectify`)"
        )
    if disparity_left is None and pipeline is None:
        raise ConfigError("a landscape needs a reference: give a disparity or a model")
    if "model" in names and pipeline is None:
        raise ConfigError("the right input 'model' needs a model (--model)")
    if window_ms is None:
        window_ms = pipeline.inputs.window_ms if pipeline is not None else 50.0
    bins = pipeline.inputs.num_bins if pipeline is not None else 5
    own_history = pipeline.inputs.recon_history if pipeline is not None else 0
    windows, last, window_us = event_windows(
        events,
        t_end_us=t_end_us,
        window_ms=window_ms,
        history=max(history, own_history),
        num_bins=bins,
    )
    if disparity_left is not None:
        for label, d in (("disparity", disparity_left), ("right disparity", disparity_right)):
            if d is not None and np.shape(d) != (H, W):
                raise ShapeError(f"the {label} is {np.shape(d)} but the image is {(H, W)}")
        reference = {"kind": "ground truth", "left_right_check": disparity_right is not None}
        d_left, d_right = disparity_left, disparity_right
    else:
        t_end = int(t_end_us) if t_end_us is not None else int(events.t[-1]) + 1
        d_left, d_right = pipeline.predict(image, events, t_end_us=t_end, window_ms=window_ms)
        reference = {"kind": "model", "model": pipeline.describe(), "left_right_check": True}
    inputs: dict[str, torch.Tensor] = {}
    for name in names:
        if name == "model":
            own = windows[-(own_history + 1) :]
            right = pipeline.right_from_voxel(
                own[-1:], window_us=window_us, history=own[None, :-1] if own_history else None
            )
            inputs[f"model ({pipeline.inputs.describe()})"] = right.float().cpu()
        else:
            mine = windows[-(history + 1) :]
            inputs.update(
                right_inputs(mine, last, window_us=window_us, names=(name,), device=device)
            )
    left_t = left_tensor(image)
    landscapes = {
        name: compute_landscapes(
            left_t,
            right,
            _plane(d_left),
            _plane(d_right),
            losses=tuple(losses or LOSSES),
            grid=grid or ShiftGrid(),
            progress=progress,
        )
        for name, right in inputs.items()
    }
    reference |= {"window_ms": float(window_ms), "history_windows": int(history)}
    return landscapes, reference
