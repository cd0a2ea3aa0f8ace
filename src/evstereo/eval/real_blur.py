"""Motion-blur cases on real stereo pairs: a real left image blurred along a known motion, and
the right events of the real right image moving along the same motion.

Both cameras sit on one rig, so one trajectory (:func:`evstereo.sim.moving_image.trajectory`,
ending at the pair's rectified pose) moves both images. The left camera exposes over the last
``exposure_ms`` of it, ``[t_start, t_end)``, and records the mean of the moving image in linear
light (:func:`~evstereo.sim.moving_image.blurred_along`); its sharp frame at a time ``t`` is
the left image at the pose of ``t`` (:meth:`BlurCase.sharp_at`). The image content moves, so
the ground-truth disparity at ``t`` is the pair's moved by the same offset
(:meth:`BlurCase.disparity_at`). The right events come from
:func:`~evstereo.sim.moving_image.events_of_moving_image` and cover ``[0, t_end)``.

Examples:
    >>> case = build_blur_case(data / "middlebury2003-cones", 160 / 450)  # doctest: +SKIP
    >>> case.blurred.shape, case.motion_px  # doctest: +SKIP
    ((133, 160, 3), 16.0)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from evstereo.data.middlebury import StereoPair, read_middlebury, rescale_pair
from evstereo.errors import ConfigError
from evstereo.eval.real_cases import case_seed
from evstereo.events.container import Events
from evstereo.sim.moving_image import (
    Trajectory,
    blurred_along,
    events_of_moving_image,
    trajectory,
    warp_image,
)

DEFAULT_EXPOSURE_MS = 200.0
"""The left exposure, milliseconds."""
DEFAULT_DURATION_MS = 300.0
DEFAULT_BLUR_PX = 16.0
"""Pixels the pan moves during the exposure (the EDI paper's examples blur over 8-20 px)."""


@dataclass(frozen=True)
class BlurCase:
    """One real pair with a motion-blurred left frame (module docstring).

    Attributes:
        scene: the scene folder's name.
        pair: the rescaled real pair at its rectified pose.
        path: the common trajectory of both images.
        events: right-view events, times in ``[0, t_end_us)``.
        blurred: ``(H, W, 3)`` float32, the left frame exposed over ``[t_start_us, t_end_us)``.
        t_start_us, t_end_us: the exposure, half open, microseconds.
    """

    scene: str
    pair: StereoPair
    path: Trajectory
    events: Events
    blurred: np.ndarray
    t_start_us: int
    t_end_us: int

    @property
    def t_ref_us(self) -> int:
        """The exposure's middle (EDI's default reference time)."""
        return (self.t_start_us + self.t_end_us) // 2

    def pose_at(self, t_us: int) -> tuple[float, float]:
        """``(dx, dy)`` offset of the images at ``t_us``, pixels (linear between sub-frames)."""
        t = self.path.t_us.astype(np.float64)
        return float(np.interp(t_us, t, self.path.dx)), float(np.interp(t_us, t, self.path.dy))

    @property
    def motion_px(self) -> float:
        """How far the image moves during the exposure, pixels."""
        (x0, y0), (x1, y1) = self.pose_at(self.t_start_us), self.pose_at(self.t_end_us - 1)
        return float(np.hypot(x1 - x0, y1 - y0))

    def content_mask(self) -> np.ndarray:
        """``(H, W)`` bool: the left pixels that show the real image at every pose of the
        exposure. Moving an image brings content in at its border, and
        :func:`~evstereo.sim.moving_image.warp_image` fills it by reflection, which no camera
        would record and for which the pair has no disparity: the benchmarks score inside
        this mask (pure pans and shakes; a zoom keeps the whole frame)."""
        H, W = self.pair.shape
        inside = (self.path.t_us >= self.t_start_us) & (self.path.t_us < self.t_end_us)
        dx, dy = self.path.dx[inside], self.path.dy[inside]
        cols, rows = np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64)
        # the content at x came from x - dx: real while 0 <= x - dx <= W - 1 for every pose
        ok_x = (cols[None, :] - dx.max() >= 0) & (cols[None, :] - dx.min() <= W - 1)
        ok_y = (rows[:, None] - dy.max() >= 0) & (rows[:, None] - dy.min() <= H - 1)
        return np.asarray(ok_x & ok_y)

    def sharp_at(self, t_us: int) -> np.ndarray:
        """``(H, W, 3)`` float32 the left camera's sharp frame at ``t_us``."""
        return warp_image(self.pair.left, *self.pose_at(t_us))

    def disparity_at(self, t_us: int, view: str = "left") -> np.ndarray | None:
        """``(H, W)`` float32 ground truth at ``t_us`` on the ``view`` grid, NaN unknown (and
        where the moved map leaves the image); None for a right view the scene lacks."""
        d = self.pair.disparity_left if view == "left" else self.pair.disparity_right
        if d is None:
            return None
        dx, dy = self.pose_at(t_us)
        H, W = d.shape
        grid_x = (np.arange(W, dtype=np.float32)[None, :] - np.float32(dx)).repeat(H, 0)
        grid_y = (np.arange(H, dtype=np.float32)[:, None] - np.float32(dy)).repeat(W, 1)
        return cv2.remap(
            d.astype(np.float32), grid_x, grid_y, cv2.INTER_NEAREST,
            borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"),
        )  # fmt: skip


def build_blur_case(
    folder: str | Path,
    scale: float,
    *,
    motion: str = "pan",
    preset: str = "clean",
    exposure_ms: float = DEFAULT_EXPOSURE_MS,
    duration_ms: float = DEFAULT_DURATION_MS,
    blur_px: float = DEFAULT_BLUR_PX,
    seed: int = 0,
    pair: StereoPair | None = None,
) -> BlurCase:
    """The scene in ``folder`` (or ``pair`` at full size) at ``scale``, both images moved along
    one ``motion``; the left exposed over the last ``exposure_ms`` of it.

    ``blur_px`` sets the motion's speed: a pan moves the image that many pixels during the
    exposure, at every scale (the other motions scale with the same speed).

    Raises:
        FormatError: not a Middlebury scene folder.
        ConfigError: an exposure longer than the trajectory, unknown motion or preset.
    """
    if not (0 < exposure_ms <= duration_ms and blur_px > 0):
        raise ConfigError(
            f"exposure_ms must be in (0, duration_ms = {duration_ms}] and blur_px > 0, got "
            f"{exposure_ms} and {blur_px}"
        )
    full = pair if pair is not None else read_middlebury(folder)
    scaled = rescale_pair(full, scale)
    H, W = scaled.shape
    s = case_seed(full.name, motion, preset, scale, seed)
    speed = blur_px / (W * exposure_ms * 1e-3)  # image widths per second
    path = trajectory(motion, H, W, duration_ms=duration_ms, speed=speed, seed=s)
    events = events_of_moving_image(scaled.right, path, preset=preset, seed=s)
    t_end = int(path.t_us[-1]) + 1
    t_start = t_end - round(exposure_ms * 1e3)
    return BlurCase(
        scene=full.name,
        pair=scaled,
        path=path,
        events=events,
        blurred=blurred_along(scaled.left, path, t_start, t_end),
        t_start_us=t_start,
        t_end_us=t_end,
    )
