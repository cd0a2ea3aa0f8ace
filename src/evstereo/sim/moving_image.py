"""Events of a still image moved in front of the event camera along a short trajectory.

The way to give a real photograph an event view: the image is warped along a trajectory that
**ends at its own pose** (offset 0, zoom 1), sampled finely enough that no pixel moves more
than ``max_step_px`` between two sub-frames, and the warped frames go through
:class:`~evstereo.sim.EventSimulator`. The last frame is the image itself, so a real right
image gives right-view events whose latest window matches the real left image's geometry
(the ground-truth disparity of the pair holds at the trajectory's end).

Motions (:data:`MOTIONS`), each over the whole duration and relative to the image width ``W``
(so that one motion means the same thing at every scale):

* ``pan``: horizontal translation at ``speed`` ``W`` per second, ending at 0;
* ``jitter``: a smooth 2-D random path (three sinusoids per axis, seeded), about 2 % of ``W``;
* ``pan-shake``: the pan plus a vertical shake of 1 % of ``W`` at 12 Hz;
* ``zoom``: a zoom about the centre from ``1 + speed * duration`` down to 1 (1.11 at the
  defaults).

An offset ``(dx, dy)`` moves the content right and down: the frame at offset ``(dx, dy)``
shows at ``(x, y)`` what the image holds at ``(x - dx, y - dy)``. Borders reflect.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from evstereo.errors import ConfigError, ShapeError
from evstereo.events.container import Events
from evstereo.sim.simulator import EventSimulator
from evstereo.sim.video import to_linear_luminance

MOTIONS = ("pan", "jitter", "pan-shake", "zoom")
"""The trajectories :func:`trajectory` knows."""

DEFAULT_SPEED = 0.375
"""Pan speed in image widths per second (60 px/s at 160 columns)."""


@dataclass(frozen=True)
class Trajectory:
    """Poses of the image over time: offsets in pixels and a zoom about the centre.

    Attributes:
        t_us: ``(T,)`` int64 microseconds, strictly increasing, ending at the duration.
        dx, dy: ``(T,)`` float64 offsets, pixels (0 at the end).
        zoom: ``(T,)`` float64 scale factors (1 at the end).
    """

    t_us: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    zoom: np.ndarray


def _pose(motion: str, u: np.ndarray, width: int, duration_s: float, speed: float, seed: int):
    """Offsets and zoom at normalised times ``u`` in [0, 1] (not yet pinned to 0 at u = 1)."""
    zero = np.zeros_like(u)
    if motion == "pan":
        return speed * width * duration_s * (1.0 - u), zero, zero + 1.0
    if motion == "pan-shake":
        shake = 0.01 * width * np.sin(2 * math.pi * 12.0 * duration_s * u)
        return speed * width * duration_s * (1.0 - u), shake, zero + 1.0
    if motion == "zoom":
        return zero, zero, 1.0 + speed * duration_s * (1.0 - u)
    if motion == "jitter":
        rng = np.random.default_rng(seed)
        amplitude = 0.02 * width / math.sqrt(3.0)
        axes = []
        for _ in range(2):
            freq = rng.uniform(2.0, 9.0, 3) * duration_s  # cycles over the duration
            phase = rng.uniform(0, 2 * math.pi, 3)
            axes.append(amplitude * np.sin(2 * math.pi * freq[:, None] * u + phase[:, None]).sum(0))
        return axes[0], axes[1], zero + 1.0
    raise ConfigError(f"unknown motion {motion!r}; known motions: {list(MOTIONS)}")


def trajectory(
    motion: str,
    height: int,
    width: int,
    *,
    duration_ms: float = 300.0,
    speed: float = DEFAULT_SPEED,
    max_step_px: float = 0.4,
    seed: int = 0,
) -> Trajectory:
    """The sub-frame poses of ``motion`` over ``duration_ms``, ending at the image's own pose.

    Args:
        motion: one of :data:`MOTIONS`.
        height, width: the image size ``H`` x ``W``.
        duration_ms: the trajectory's length, milliseconds (ends at ``t = duration``).
        speed: pan speed in widths per second (zoom rate scales with it).
        max_step_px: the largest motion of any pixel between two sub-frames.
        seed: the jitter's random path.

    Raises:
        ConfigError: unknown motion or non-positive duration, speed or step.
    """
    if not (duration_ms > 0 and speed >= 0 and max_step_px > 0):
        raise ConfigError(
            f"duration_ms and max_step_px must be > 0 and speed >= 0, got {duration_ms}, "
            f"{max_step_px}, {speed}"
        )
    duration_s = duration_ms * 1e-3
    fine = np.linspace(0.0, 1.0, 4097)
    dx, dy, zoom = _pose(motion, fine, width, duration_s, speed, seed)
    half_diagonal = 0.5 * math.hypot(height, width)
    step = np.hypot(np.diff(dx), np.diff(dy)) + np.abs(np.diff(zoom)) * half_diagonal
    count = max(8, math.ceil(1.02 * step.sum() / max_step_px) + 1)
    # equal path lengths between sub-frames (times follow), plus a floor of even time steps
    arc = np.concatenate([[0.0], np.cumsum(step)])
    arc = arc / arc[-1] if arc[-1] > 0 else fine
    u = np.interp(np.linspace(0.0, 1.0, count), 0.999 * arc + 0.001 * fine, fine)
    dx, dy, zoom = _pose(motion, u, width, duration_s, speed, seed)
    t_us = np.rint(u * duration_ms * 1e3).astype(np.int64)
    keep = np.concatenate([[True], np.diff(t_us) > 0])
    return Trajectory(
        t_us=t_us[keep],
        dx=(dx - dx[-1])[keep],
        dy=(dy - dy[-1])[keep],
        zoom=(zoom / zoom[-1])[keep],
    )


def warp_image(image: np.ndarray, dx: float, dy: float, zoom: float = 1.0) -> np.ndarray:
    """``image`` moved by ``(dx, dy)`` pixels and zoomed by ``zoom`` about its centre (cubic
    interpolation, reflected borders, clipped to [0, 1]).

    Args:
        image: ``(H, W)`` or ``(H, W, C)`` float32.

    Returns:
        The same shape and dtype.
    """
    H, W = image.shape[:2]
    cx, cy = (W - 1) / 2.0, (H - 1) / 2.0
    matrix = np.array(
        [[zoom, 0.0, cx - zoom * cx + dx], [0.0, zoom, cy - zoom * cy + dy]], np.float64
    )
    out = cv2.warpAffine(
        image, matrix, (W, H), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT101
    )
    return np.clip(out, 0.0, 1.0).astype(image.dtype, copy=False)


def moving_frames(image: np.ndarray, path: Trajectory) -> np.ndarray:
    """The frames of ``image`` along ``path``: ``(T, H, W[, C])`` float32 (the last is
    ``image`` itself)."""
    frames = [
        warp_image(image, dx, dy, z) for dx, dy, z in zip(path.dx, path.dy, path.zoom, strict=True)
    ]
    frames[-1] = image.astype(np.float32)
    return np.stack(frames)


def events_of_moving_image(
    image: np.ndarray,
    path: Trajectory,
    *,
    preset: str = "clean",
    seed: int = 0,
) -> Events:
    """The events an event camera sees while ``image`` moves along ``path``.

    Args:
        image: ``(H, W, 3)`` RGB or ``(H, W)`` gray, float in [0, 1], sRGB-encoded (as a
            photograph is stored); the simulator sees its linear luminance.
        path: from :func:`trajectory`.
        preset: the simulator preset (``clean``, ``noisy``, ``v2e_default``).
        seed: the simulator's seed (thresholds, noise).

    Returns:
        Events on the ``H`` x ``W`` sensor with times in ``[0, path.t_us[-1]]`` microseconds.

    Raises:
        ShapeError: not an image of those shapes.
    """
    image = np.asarray(image, np.float32)
    if image.ndim == 3 and image.shape[2] == 3:
        bgr = np.ascontiguousarray(image[:, :, ::-1])
    elif image.ndim == 2:
        bgr = image
    else:
        raise ShapeError(f"the image must be (H, W) or (H, W, 3), got shape {image.shape}")
    luminance = to_linear_luminance(bgr)
    frames = moving_frames(luminance, path)
    H, W = luminance.shape
    simulator = EventSimulator.from_preset(preset, H, W, seed=seed)
    return simulator.simulate(frames, path.t_us)


def blurred_along(
    image: np.ndarray, path: Trajectory, t_start_us: int, t_end_us: int
) -> np.ndarray:
    """The image a camera with exposure ``[t_start_us, t_end_us)`` records while ``image``
    moves along ``path``: the mean, in linear light, of the poses in the exposure.

    Args:
        image: ``(H, W)`` or ``(H, W, 3)`` float in [0, 1], sRGB-encoded.

    Returns:
        The same shape, float32 sRGB-encoded in [0, 1].

    Raises:
        ConfigError: no pose of ``path`` inside the exposure.
    """
    inside = (path.t_us >= t_start_us) & (path.t_us < t_end_us)
    if not inside.any():
        raise ConfigError(
            f"the trajectory has no pose in the exposure [{t_start_us}, {t_end_us}) us"
        )
    values = np.asarray(image, np.float32)
    linear = np.where(values <= 0.04045, values / 12.92, ((values + 0.055) / 1.055) ** 2.4)
    total = np.zeros_like(linear, dtype=np.float64)
    for dx, dy, z in zip(path.dx[inside], path.dy[inside], path.zoom[inside], strict=True):
        total += warp_image(linear.astype(np.float32), dx, dy, z)
    mean = np.clip(total / inside.sum(), 0.0, 1.0)
    encoded = np.where(mean <= 0.0031308, mean * 12.92, 1.055 * mean ** (1 / 2.4) - 0.055)
    return encoded.astype(np.float32)
