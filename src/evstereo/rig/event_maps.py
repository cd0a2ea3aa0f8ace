"""Event side of rectification: per-pixel forward maps and rectified events.

A :class:`ForwardMap` gives, for each *raw* sensor pixel, its *rectified* position (the layout
of DSEC's ``rectify_map.h5``). :func:`rectify_events` moves events through it and keeps their
sub-pixel positions in :class:`RectifiedEvents`, whose representations splat them bilinearly
(:mod:`evstereo.events.splat`), so a magnifying rectification leaves no empty lines.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from evstereo.errors import FormatError, ShapeError
from evstereo.events import Events
from evstereo.events.splat import splat_count_image, splat_voxel_grid
from evstereo.rig.rectify import StereoRectification, rectify_points


@dataclass(frozen=True, eq=False)
class ForwardMap:
    """Forward map of an event sensor: for each *raw* pixel, its *rectified* position.

    Attributes:
        xy: ``(h, w, 2)`` float32 rectified ``(x, y)`` per raw pixel ``(row, column)``
            (``h, w`` the raw sensor size), the layout of DSEC's ``rectify_map.h5``.
        height, width: size of the rectified view the positions refer to.
    """

    xy: np.ndarray
    height: int
    width: int

    def __post_init__(self) -> None:
        xy = np.asarray(self.xy, dtype=np.float32)
        if xy.ndim != 3 or xy.shape[2] != 2:
            raise ShapeError(f"a forward map must have shape (h, w, 2), got {xy.shape}")
        object.__setattr__(self, "xy", xy)

    @property
    def raw_size(self) -> tuple[int, int]:
        """``(h, w)`` of the raw sensor."""
        return self.xy.shape[0], self.xy.shape[1]


def event_forward_map(rectification: StereoRectification, side: str = "right") -> ForwardMap:
    """The :class:`ForwardMap` of one view: every raw pixel undistorted and rectified with
    ``cv2.undistortPoints(..., R, P)``."""
    camera, _, _ = rectification.view(side)
    ys, xs = np.mgrid[0 : camera.height, 0 : camera.width]
    raw = np.stack([xs.ravel(), ys.ravel()], 1).astype(np.float64)
    rect = rectify_points(raw, rectification, side)
    return ForwardMap(
        rect.reshape(camera.height, camera.width, 2), rectification.height, rectification.width
    )


def read_dsec_rectify_map(
    path: str | os.PathLike[str], height: int = 480, width: int = 640
) -> ForwardMap:
    """DSEC's ``rectify_map.h5`` (key ``rectify_map``, ``(480, 640, 2)``) as a :class:`ForwardMap`
    onto a rectified view of ``height`` x ``width`` (DSEC: the same 480x640).

    Raises:
        FormatError: the file is missing or has no ``rectify_map`` dataset of shape (h, w, 2).
    """
    import h5py

    try:
        with h5py.File(path, "r") as handle:
            if "rectify_map" not in handle:
                raise FormatError(f"{path} has no 'rectify_map' dataset (it has {list(handle)})")
            xy = handle["rectify_map"][()]
    except OSError as exc:
        if isinstance(exc, FormatError):
            raise
        raise FormatError(f"cannot read {path} as HDF5: {exc}") from exc
    if xy.ndim != 3 or xy.shape[2] != 2:
        raise FormatError(f"{path}: rectify_map must have shape (h, w, 2), got {xy.shape}")
    return ForwardMap(xy, height, width)


@dataclass(frozen=True, eq=False)
class RectifiedEvents:
    """Events moved to a rectified view, with their sub-pixel (or rounded) positions.

    Attributes:
        x, y: ``(E,)`` float32 rectified positions, pixels; whole numbers when not sub-pixel.
        t: ``(E,)`` int64 microseconds; ``p``: ``(E,)`` int8 ±1.
        height, width: the rectified view's size.
        index: ``(E,)`` int64 index of each kept event in the input stream.
    """

    x: np.ndarray
    y: np.ndarray
    t: np.ndarray
    p: np.ndarray
    height: int
    width: int
    index: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def to_voxel_grid(
        self,
        num_bins: int,
        normalize: bool = True,
        t_start_us: int | None = None,
        t_end_us: int | None = None,
        *,
        allow_empty: bool = False,
    ) -> np.ndarray:
        """``(B, H, W)`` float32 voxel grid with each event splatted bilinearly at its
        position (:func:`evstereo.events.splat.splat_voxel_grid`): a magnifying rectification
        leaves no empty lines. Arguments as in :func:`evstereo.events.to_voxel_grid`."""
        return splat_voxel_grid(
            self.x, self.y, self.t, self.p, num_bins, self.height, self.width,
            normalize=normalize, t_start_us=t_start_us, t_end_us=t_end_us,
            allow_empty=allow_empty,
        )  # fmt: skip

    def to_count_image(self) -> np.ndarray:
        """``(2, H, W)`` float32 ON / OFF counts, each event splatted bilinearly
        (:func:`evstereo.events.splat.splat_count_image`)."""
        return splat_count_image(self.x, self.y, self.p, self.height, self.width)

    def to_events(self) -> Events:
        """An :class:`~evstereo.events.Events` on the rectified view, positions rounded
        (whole pixels: use :meth:`to_voxel_grid` or :meth:`to_count_image` to keep the
        sub-pixel positions)."""
        return Events(
            x=np.rint(self.x).astype(np.uint16),
            y=np.rint(self.y).astype(np.uint16),
            t=self.t,
            p=self.p,
            height=self.height,
            width=self.width,
        )


def rectify_events(
    events: Events,
    rectification: StereoRectification | ForwardMap,
    *,
    subpixel: bool = False,
    side: str = "right",
) -> RectifiedEvents:
    """Undistort and rectify every event's position through a per-pixel forward map.

    Args:
        events: raw events of the ``side`` camera (sensor size = the camera's).
        rectification: a :class:`StereoRectification` (its :func:`event_forward_map` of
            ``side`` is computed) or a :class:`ForwardMap` (e.g. DSEC's rectify_map.h5).
        subpixel: keep float positions; otherwise positions are rounded to whole pixels.

    Returns:
        :class:`RectifiedEvents` without the events whose rounded position leaves the
        rectified frame; order and times unchanged.

    Raises:
        ShapeError: the events' sensor size is not the map's raw size.
    """
    mapping = (
        rectification
        if isinstance(rectification, ForwardMap)
        else event_forward_map(rectification, side)
    )
    if events.sensor_size != mapping.raw_size:
        raise ShapeError(
            f"events come from a {events.height}x{events.width} sensor but the forward map is "
            f"for {mapping.raw_size[0]}x{mapping.raw_size[1]}"
        )
    xy = mapping.xy[events.y, events.x]  # (E, 2)
    x, y = xy[:, 0], xy[:, 1]
    xr, yr = np.rint(x), np.rint(y)
    keep = np.isfinite(x) & np.isfinite(y)
    keep &= (xr >= 0) & (xr < mapping.width) & (yr >= 0) & (yr < mapping.height)
    index = np.flatnonzero(keep)
    if not subpixel:
        x, y = xr, yr
    return RectifiedEvents(
        x=x[index].astype(np.float32),
        y=y[index].astype(np.float32),
        t=events.t[index],
        p=events.p[index],
        height=mapping.height,
        width=mapping.width,
        index=index.astype(np.int64),
    )
