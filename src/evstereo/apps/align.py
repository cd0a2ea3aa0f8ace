"""Aligning the event camera's events to the intensity camera by disparity.

Rig conventions (``docs/conventions.md``): left = intensity camera, right = event camera, rectified, so a
scene point at column ``x_r`` of the right view is at ``x_l = x_r + D^r(y, x_r)`` of the left
view, with ``D^r`` the disparity on the right grid. Moving the events therefore needs the
**right-view** disparity: each event is looked up at its own pixel. :func:`align_events` is that
operation (a thin layer over :func:`evstereo.events.warp_by_disparity`).

A stereo net (and most ground truth) gives ``D^l`` on the left grid instead.
:func:`left_to_right_disparity` turns it into ``D^r`` by forward splatting: every left pixel
``(y, x_l)`` with disparity ``d`` lands at ``x_r = round(x_l - d)`` of the right grid. Where
several left pixels land on one right pixel, the **larger disparity wins** (z-order: the nearer
surface occludes the farther one). Right pixels that no left pixel reaches are holes: parts of
the scene the left camera does not see (occluded by a nearer object, or outside its field of
view) and gaps where a slanted surface is stretched. With ``fill="background"`` each hole takes
the **smaller** of the nearest valid disparities to its left and right on the same row — the
farther surface, which is what an occluded strip shows — and with ``fill="none"`` holes stay
NaN (their events are then dropped by the alignment). Rows without any valid value stay NaN.

Glossary: ``H``, ``W`` rows and columns, ``E`` events.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from evstereo.errors import ConfigError, FormatError, ShapeError
from evstereo.events import Events, warp_by_disparity

FILLS = ("background", "none")
"""The accepted ``fill`` modes of :func:`left_to_right_disparity`."""


def align_events(
    events: Events,
    disparity_right: np.ndarray,
    *,
    rounding: str = "nearest",
) -> Events:
    """Move right-view events into the left (intensity) view: ``x_l = round(x_r + D^r)``.

    Args:
        events: right-view events, sensor ``H`` x ``W``.
        disparity_right: ``(H, W)`` float disparity on the right grid, pixels, NaN = invalid.
        rounding: ``"nearest"``, ``"floor"`` or ``"ceil"`` (see
            :func:`evstereo.events.warp_by_disparity`).

    Returns:
        The ``E' <= E`` events that land inside the left sensor (same size), sorted by time,
        with ``y``, ``t`` and ``p`` unchanged. Events on invalid disparity are dropped.

    Raises:
        ShapeError: ``disparity_right`` is not ``(H, W)``.

    Examples:
        >>> ev = Events(x=[0, 1], y=[0, 0], t=[0, 5], p=[1, -1], height=1, width=4)
        >>> align_events(ev, np.full((1, 4), 2.0)).x.tolist()
        [2, 3]
    """
    return warp_by_disparity(events, disparity_right, rounding=rounding)


def _fill_background(disparity: np.ndarray) -> np.ndarray:
    """Fill NaN holes of ``(H, W)`` rows with the smaller nearest valid neighbour on the row."""
    H, W = disparity.shape
    valid = np.isfinite(disparity)
    cols = np.broadcast_to(np.arange(W), (H, W))
    left_idx = np.maximum.accumulate(np.where(valid, cols, -1), axis=1)  # (H, W), -1: none
    # nearest valid column at or right of each pixel: accumulate the minimum from the right
    right_idx = np.minimum.accumulate(np.where(valid, cols, W)[:, ::-1], axis=1)[:, ::-1]
    rows = np.arange(H)[:, None]
    from_left = np.where(left_idx >= 0, disparity[rows, np.clip(left_idx, 0, W - 1)], np.inf)
    from_right = np.where(right_idx < W, disparity[rows, np.clip(right_idx, 0, W - 1)], np.inf)
    filled = np.minimum(from_left, from_right)
    filled[np.isinf(filled)] = np.nan
    return np.where(valid, disparity, filled).astype(np.float32)


def left_to_right_disparity(
    disparity_left: np.ndarray,
    *,
    fill: str = "background",
) -> np.ndarray:
    """The right-view disparity ``D^r`` of a left-view disparity ``D^l`` by forward splatting.

    Each valid left pixel ``(y, x_l)`` with disparity ``d`` writes ``d`` to the right pixel
    ``(y, round(x_l - d))`` (halves go right); where several write to one pixel the largest
    ``d`` wins (the nearest surface). Holes are then filled as ``fill`` says (module docstring).

    Args:
        disparity_left: ``(H, W)`` float disparity on the left grid, pixels ``>= 0``, NaN =
            invalid.
        fill: ``"background"`` (holes take the smaller nearest valid value on their row) or
            ``"none"`` (holes stay NaN).

    Returns:
        ``(H, W)`` float32 ``D^r``, NaN where invalid.

    Raises:
        ShapeError: ``disparity_left`` is not a real 2-D array.
        ValueError: an unknown ``fill``.

    Examples:
        >>> d_l = np.array([[1.0, 1.0, 1.0, 3.0, 3.0, 1.0]])
        >>> left_to_right_disparity(d_l, fill="none").tolist()
        [[3.0, 3.0, nan, nan, 1.0, nan]]
    """
    if fill not in FILLS:
        raise ValueError(f"fill must be one of {list(FILLS)}, got {fill!r}")
    d = np.asarray(disparity_left)
    if d.ndim != 2 or d.dtype.kind not in "fiu":
        raise ShapeError(
            f"disparity_left must be a real (H, W) array, got shape {d.shape}, dtype {d.dtype}"
        )
    H, W = d.shape
    d = d.astype(np.float64)
    ys, xs = np.nonzero(np.isfinite(d))
    values = d[ys, xs]  # (P,)
    x_right = np.floor(xs - values + 0.5).astype(np.int64)
    inside = (x_right >= 0) & (x_right < W)
    target = ys[inside] * W + x_right[inside]  # (P',) flat right-grid index
    values = values[inside]
    out = np.full(H * W, np.nan)
    if target.size:
        order = np.lexsort((values, target))  # by target, then disparity ascending
        target, values = target[order], values[order]
        last = np.r_[target[1:] != target[:-1], True]  # the largest disparity of each target
        out[target[last]] = values[last]
    out = out.reshape(H, W).astype(np.float32)
    return _fill_background(out) if fill == "background" else out


def align_events_from_left_disparity(
    events: Events,
    disparity_left: np.ndarray,
    *,
    rounding: str = "nearest",
    fill: str = "background",
) -> Events:
    """Align right-view events with a **left-view** disparity: :func:`left_to_right_disparity`
    (z-ordered forward splatting and hole filling), then :func:`align_events`.

    Args:
        events: right-view events, sensor ``H`` x ``W``.
        disparity_left: ``(H, W)`` float ``D^l`` on the left grid, pixels, NaN = invalid.
        rounding: of the aligned columns, as in :func:`align_events`.
        fill: hole filling of the converted ``D^r``, as in :func:`left_to_right_disparity`.

    Returns:
        The aligned events (left view), sorted by time.

    Raises:
        ShapeError: ``disparity_left`` is not ``(H, W)`` of the events' sensor.
    """
    d = np.asarray(disparity_left)
    if d.shape != events.sensor_size:
        raise ShapeError(
            f"disparity_left must have the events' sensor shape (H, W) = {events.sensor_size}, "
            f"got {d.shape}"
        )
    return align_events(events, left_to_right_disparity(d, fill=fill), rounding=rounding)


def visible_in_right(
    disparity_left: np.ndarray,
    disparity_right: np.ndarray | None = None,
    *,
    threshold_px: float = 1.0,
) -> np.ndarray:
    """``(H, W)`` bool: the left pixels whose scene point the right camera sees.

    A left pixel ``(y, x_l)`` with disparity ``d`` is visible when its partner
    ``x_r = round(x_l - d)`` lies on the right sensor and the right view's disparity there
    agrees, ``|D^r(y, x_r) - d| < threshold_px`` (else a nearer surface hides the point from
    the right camera). Without ``disparity_right``, ``D^r`` is splatted from ``D^l``
    (:func:`left_to_right_disparity`, holes left NaN).

    Raises:
        ShapeError: the maps are not real ``(H, W)`` arrays of one shape.
    """
    d_l = np.asarray(disparity_left, dtype=np.float64)
    if d_l.ndim != 2:
        raise ShapeError(f"disparity_left must be (H, W), got shape {d_l.shape}")
    if disparity_right is None:
        d_r = left_to_right_disparity(d_l, fill="none").astype(np.float64)
    else:
        d_r = np.asarray(disparity_right, dtype=np.float64)
        if d_r.shape != d_l.shape:
            raise ShapeError(
                f"disparity_right must have disparity_left's shape {d_l.shape}, got {d_r.shape}"
            )
    height, width = d_l.shape
    x_r = np.floor(np.arange(width)[None, :] - d_l + 0.5)  # NaN where D^l is
    inside = np.isfinite(x_r) & (x_r >= 0) & (x_r < width)
    cols = np.where(inside, x_r, 0).astype(np.int64)
    partner = d_r[np.arange(height)[:, None], cols]
    return inside & (np.abs(partner - d_l) < threshold_px)


def gather_events_to_left(
    events: Events,
    disparity_left: np.ndarray,
    *,
    visible: np.ndarray | None = None,
) -> Events:
    """Align right-view events by **pulling**: every left pixel ``(y, x_l)`` takes the events
    of its partner ``(y, round(x_l - D^l))`` on the right sensor.

    Unlike moving each event by ``D^r`` (:func:`align_events`), every left pixel gets exactly
    one pixel's event stream: none are doubled where a surface is compressed in the left view
    or lost where it is stretched (a right pixel's events are copied to every left pixel that
    pulls them). Left pixels the right camera does not see (``visible`` False: occluded by a
    nearer surface, outside the right sensor) get no events, so EDI leaves them as they are
    rather than writing the occluder's edges into them (``docs/applications.md``).

    Args:
        events: right-view events, sensor ``H`` x ``W``.
        disparity_left: ``(H, W)`` float ``D^l`` on the left grid, pixels, NaN = invalid.
        visible: ``(H, W)`` bool, the left pixels to fill (e.g. :func:`visible_in_right`);
            default every pixel whose partner lies on the sensor.

    Returns:
        Events on the left grid, sorted by time (stable), ``y``, ``t``, ``p`` of their source.

    Raises:
        ShapeError: the maps are not ``(H, W)`` of the events' sensor.

    Examples:
        >>> ev = Events(x=[0, 1], y=[0, 0], t=[0, 5], p=[1, -1], height=1, width=4)
        >>> gather_events_to_left(ev, np.array([[0.0, 1.0, 2.0, 9.0]])).x.tolist()
        [0, 1, 2]
    """
    d = np.asarray(disparity_left, dtype=np.float64)
    H, W = events.sensor_size
    if d.shape != (H, W):
        raise ShapeError(
            f"disparity_left must have the events' sensor shape (H, W) = {(H, W)}, got {d.shape}"
        )
    x_r = np.floor(np.arange(W)[None, :] - d + 0.5)
    use = np.isfinite(x_r) & (x_r >= 0) & (x_r < W)
    if visible is not None:
        visible = np.asarray(visible, dtype=bool)
        if visible.shape != (H, W):
            raise ShapeError(f"visible must be (H, W) = {(H, W)}, got {visible.shape}")
        use &= visible
    left_pixels = np.flatnonzero(use)  # (P,) flat left pixels that pull
    sources = (left_pixels // W) * W + x_r.ravel()[left_pixels].astype(np.int64)  # (P,)
    order = np.argsort(sources, kind="stable")
    sources, left_pixels = sources[order], left_pixels[order]
    first = np.searchsorted(sources, np.arange(H * W), side="left")  # (H W,)
    count = np.searchsorted(sources, np.arange(H * W), side="right") - first
    pixel = events.y.astype(np.int64) * W + events.x.astype(np.int64)  # (E,)
    copies = count[pixel]  # (E,) left pixels each event goes to
    event_index = np.repeat(np.arange(len(events)), copies)
    rank = np.arange(event_index.size) - np.repeat(np.cumsum(copies) - copies, copies)
    target = left_pixels[first[pixel][event_index] + rank]
    keep = np.argsort(event_index, kind="stable")  # already time-ordered: events are sorted
    target, event_index = target[keep], event_index[keep]
    return Events(
        x=(target % W).astype(np.uint16),
        y=(target // W).astype(np.uint16),
        t=events.t[event_index],
        p=events.p[event_index],
        height=H,
        width=W,
    )


DEFAULT_FATTEN_PX = 2
"""How far :func:`fatten_foreground` spreads the foreground before events are pulled to the left
grid (``evstereo align --method pull``), chosen on a blur-heavy validation set:
``scripts/tune_alignment_fatten.py``, ``docs/results/alignment_fatten.md``."""


def fatten_foreground(disparity: np.ndarray, radius_px: int) -> np.ndarray:
    """``(H, W)`` float32: each pixel the largest disparity within ``radius_px`` on its row.

    Nearer surfaces (larger disparity, in either view) spread ``radius_px`` over the background
    beside them. During an exposure a foreground edge sweeps over the background pixels next to
    it, and the events those pixels record are the foreground edge's, which the other camera
    sees at the foreground's disparity: fattened, a frame-time map pulls them from the right
    place (:func:`gather_events_to_left_subpixel`). NaN pixels stay NaN and spread nothing.
    ``radius_px`` 0 returns a copy.

    Raises:
        ShapeError: not an ``(H, W)`` map.
        ConfigError: a radius that is not a whole number >= 0.

    Examples:
        >>> fatten_foreground(np.array([[1.0, 1.0, 5.0, 1.0, np.nan]]), 1).tolist()
        [[1.0, 5.0, 5.0, 5.0, nan]]
    """
    import cv2

    d = np.asarray(disparity, dtype=np.float32)
    if d.ndim != 2:
        raise ShapeError(f"disparity must be (H, W), got shape {d.shape}")
    if int(radius_px) != radius_px or radius_px < 0:
        raise ConfigError(f"radius_px must be a whole number >= 0, got {radius_px}")
    if radius_px == 0:
        return d.copy()
    valid = np.isfinite(d)
    filled = np.where(valid, d, -np.inf).astype(np.float32)
    fat = cv2.dilate(filled, np.ones((1, 2 * int(radius_px) + 1), np.uint8))
    return np.where(valid, fat, np.nan).astype(np.float32)


def gather_events_to_left_subpixel(
    events: Events,
    disparity_left: np.ndarray,
    *,
    visible: np.ndarray | None = None,
) -> tuple[Events, np.ndarray]:
    """Pull right-view events to the left grid **between** the two right pixels that bracket
    each left pixel's partner, with linear weights.

    A left pixel ``(y, x_l)`` with disparity ``d`` sees the scene point at ``x_r = x_l - d``,
    usually between two right pixels ``x_0 = floor(x_r)`` and ``x_0 + 1``. Events sample the
    log intensity ``log I_r`` of the right view; its value at ``x_r``, linearly interpolated,
    is ``(1 - w) log I_r(x_0) + w log I_r(x_0 + 1)`` with ``w = x_r - x_0``, so the pixel's
    event sum is the same mix of its two neighbours' sums: the left pixel takes the events of
    ``x_0`` with weight ``1 - w`` and those of ``x_0 + 1`` with weight ``w``. Rounding to the
    nearest right pixel (:func:`gather_events_to_left`) instead places each event up to half a
    pixel from the edge that caused it; EDI sets a pixel's edge time by its events, so for
    fast motion that is up to half a pixel's travel time of error at every edge.
    :func:`evstereo.apps.deblur` takes the weights (``weights=``).

    Args:
        events: right-view events, sensor ``H`` x ``W``.
        disparity_left: ``(H, W)`` float ``D^l`` on the left grid, pixels, NaN = invalid.
        visible: ``(H, W)`` bool, the left pixels to fill (:func:`visible_in_right`);
            default every pixel whose nearest partner lies on the sensor.

    Returns:
        ``(events, weights)``: events on the left grid sorted by time (stable), and ``(E,)``
        float64 weights in ``(0, 1]``, the two of a left pixel's sources summing to 1 (a
        partner on the sensor's last column, or an integer ``x_r``, gives one source, weight 1).

    Raises:
        ShapeError: the maps are not ``(H, W)`` of the events' sensor.

    Examples:
        >>> ev = Events(x=[0, 1], y=[0, 0], t=[0, 5], p=[1, -1], height=1, width=3)
        >>> out, w = gather_events_to_left_subpixel(ev, np.array([[0.0, 0.25, 9.0]]))
        >>> out.x.tolist(), out.t.tolist(), w.tolist()
        ([0, 1, 1], [0, 0, 5], [1.0, 0.25, 0.75])
    """
    d = np.asarray(disparity_left, dtype=np.float64)
    H, W = events.sensor_size
    if d.shape != (H, W):
        raise ShapeError(
            f"disparity_left must have the events' sensor shape (H, W) = {(H, W)}, got {d.shape}"
        )
    x_r = np.arange(W)[None, :] - d  # (H, W) fractional partner, NaN where D^l is
    nearest = np.floor(x_r + 0.5)
    use = np.isfinite(x_r) & (nearest >= 0) & (nearest < W)
    if visible is not None:
        visible = np.asarray(visible, dtype=bool)
        if visible.shape != (H, W):
            raise ShapeError(f"visible must be (H, W) = {(H, W)}, got {visible.shape}")
        use &= visible
    x_r = np.clip(np.where(use, x_r, 0.0), 0.0, W - 1.0)  # a partner just off the sensor: its edge
    x0 = np.floor(x_r)
    w1 = x_r - x0  # weight of x0 + 1
    columns = np.arange(W)[None, :]
    parts, weights = [], []
    for source, weight in ((x0, 1.0 - w1), (x0 + 1.0, w1)):
        take = use & (weight > 0)
        # gather_events_to_left pulls from round(x_l - d'): d' = x_l - source hits source exactly
        pulled = gather_events_to_left(events, columns - source, visible=take)
        parts.append(pulled)
        weights.append(weight[pulled.y, pulled.x])
    x, y, t, p = (np.concatenate([getattr(e, k) for e in parts]) for k in "xytp")
    w = np.concatenate(weights)
    order = np.argsort(t, kind="stable")  # two time-sorted streams merged
    return Events(x=x[order], y=y[order], t=t[order], p=p[order], height=H, width=W), w[order]


def gather_events_to_left_fattened(
    events: Events,
    disparity_left: np.ndarray,
    disparity_right: np.ndarray | None = None,
    *,
    radius_px: int = DEFAULT_FATTEN_PX,
) -> tuple[Events, np.ndarray]:
    """The alignment for deblurring: both maps fattened by ``radius_px``
    (:func:`fatten_foreground`), then :func:`gather_events_to_left_subpixel` over the left
    pixels the right camera sees by those maps (:func:`visible_in_right`; without
    ``disparity_right``, ``D^r`` is splatted from the fattened ``D^l``).

    Returns:
        ``(events, weights)`` as :func:`gather_events_to_left_subpixel`.

    Raises:
        ShapeError: maps that are not ``(H, W)`` of the events' sensor.
        ConfigError: a radius that is not a whole number >= 0.
    """
    fat_left = fatten_foreground(disparity_left, radius_px)
    fat_right = None if disparity_right is None else fatten_foreground(disparity_right, radius_px)
    visible = visible_in_right(fat_left, fat_right)
    return gather_events_to_left_subpixel(events, fat_left, visible=visible)


def consistent_right_disparity(
    disparity_right: np.ndarray,
    disparity_left: np.ndarray,
    *,
    threshold_px: float = 1.0,
) -> np.ndarray:
    """``D^r`` with NaN wherever the left-right check fails, so that :func:`align_events`
    drops those events instead of moving them to a wrong place.

    A right pixel ``(y, x_r)`` passes when its partner ``x_l = x_r + D^r(y, x_r)`` lies inside
    the left image and ``|D^r(y, x_r) - D^l(y, x_l)| < threshold_px``, with ``D^l`` sampled
    linearly between the two nearest columns (nearest where a neighbour is NaN). Occluded
    pixels and wrong matches rarely pass: for EDI, an event left out leaves its pixel blurred,
    while an event moved to a wrong pixel writes a false edge there.

    Args:
        disparity_right: ``(H, W)`` float ``D^r`` on the right grid, pixels, NaN = invalid.
        disparity_left: ``(H, W)`` float ``D^l`` on the left grid, pixels, NaN = invalid.
        threshold_px: the largest disagreement kept, pixels (> 0).

    Returns:
        ``(H, W)`` float32 ``D^r``, NaN where the check fails or either input is invalid.

    Raises:
        ShapeError: the two maps are not real 2-D arrays of one shape.
        ValueError: a non-positive threshold.

    Examples:
        >>> d_r = np.array([[1.0, 1.0, 0.5, 1.0]])
        >>> d_l = np.array([[9.0, 5.0, 1.0, 1.0]])
        >>> consistent_right_disparity(d_r, d_l).tolist()  # x_r = 0 disagrees, 3 looks out
        [[nan, 1.0, 0.5, nan]]
    """
    d_r = np.asarray(disparity_right, dtype=np.float64)
    d_l = np.asarray(disparity_left, dtype=np.float64)
    if d_r.ndim != 2 or d_r.shape != d_l.shape:
        raise ShapeError(
            f"disparity_right and disparity_left must be (H, W) maps of one shape, got "
            f"{d_r.shape} and {d_l.shape}"
        )
    if not threshold_px > 0:
        raise ValueError(f"threshold_px must be > 0, got {threshold_px}")
    height, width = d_r.shape
    x_l = np.arange(width, dtype=np.float64)[None, :] + d_r  # NaN where D^r is
    inside = np.isfinite(x_l) & (x_l >= 0) & (x_l <= width - 1)
    x = np.where(inside, x_l, 0.0)
    x0 = np.floor(x).astype(np.int64)
    x1 = np.minimum(x0 + 1, width - 1)
    frac = x - x0
    rows = np.arange(height)[:, None]
    left0, left1 = d_l[rows, x0], d_l[rows, x1]
    # linear between the two columns; the finite one alone when the other is NaN
    sampled = np.where(
        np.isfinite(left0) & np.isfinite(left1),
        (1 - frac) * left0 + frac * left1,
        np.where(frac < 0.5, left0, left1),
    )
    keep = inside & (np.abs(d_r - sampled) < threshold_px)  # NaN compares false
    return np.where(keep, d_r, np.nan).astype(np.float32)


def load_disparity(path: str | os.PathLike[str]) -> np.ndarray:
    """A disparity map from a file: ``.npy`` (float, NaN invalid) or a 16-bit DSEC PNG
    (``value / 256``, 0 invalid).

    Returns:
        ``(H, W)`` float32 disparity in pixels, NaN where invalid.

    Raises:
        FormatError: a missing file, another extension, or content that is not an ``(H, W)``
            real array.
    """
    from evstereo.viz.images import read_disparity_png

    path = Path(path)
    if not path.is_file():
        raise FormatError(f"no disparity file at {path}")
    suffix = path.suffix.lower()
    if suffix == ".png":
        return read_disparity_png(path)
    if suffix != ".npy":
        raise FormatError(f"{path}: a disparity must be a .npy or a 16-bit .png, got {suffix!r}")
    try:
        d = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise FormatError(f"{path}: cannot read as a numpy array: {exc}") from exc
    d = np.squeeze(d)
    if d.ndim != 2 or d.dtype.kind not in "fiu":
        raise FormatError(
            f"{path}: a disparity must be a real (H, W) array, got shape {d.shape}, dtype {d.dtype}"
        )
    return d.astype(np.float32)
