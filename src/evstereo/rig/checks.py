"""How well a rectification fits its calibration: project random 3-D points through both raw
cameras, rectify the pixels, and measure the row disagreement and the disparity error.

This checks that rectification and projection agree with each other; it says nothing about how
accurate the calibration itself is.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from evstereo.rig.calibration import CameraModel, Rig
from evstereo.rig.rectify import StereoRectification, rectify_points


def project_points(camera: CameraModel, points: np.ndarray) -> np.ndarray:
    """``(N, 3)`` points in the camera's frame (metres) -> ``(N, 2)`` distorted pixels."""
    points = np.asarray(points, dtype=np.float64)
    if camera.is_fisheye:
        out = cv2.fisheye.projectPoints(
            points.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), camera.K, camera.distortion
        )[0]
    else:
        out = cv2.projectPoints(points, np.zeros(3), np.zeros(3), camera.K, camera.distortion)[0]
    return out.reshape(-1, 2)


@dataclass(frozen=True)
class RectificationCheck:
    """The outcome of :func:`check_rectification`.

    Attributes:
        points: 3-D points seen by both cameras.
        row_max_px, row_mean_px: ``|y_l - y_r|`` after rectification, pixels.
        disparity_max_px: largest ``|(x_l - x_r) - f B / Z|``, pixels.
        disparity_px: ``(points,)`` the rectified disparities ``x_l - x_r``.
    """

    points: int
    row_max_px: float
    row_mean_px: float
    disparity_max_px: float
    disparity_px: np.ndarray


def check_rectification(
    rig: Rig,
    rect: StereoRectification,
    *,
    n: int = 3000,
    seed: int = 0,
    depth_m: tuple[float, float] = (1.0, 20.0),
) -> RectificationCheck:
    """Rectify ``n`` random points (depth uniform in ``depth_m``) seen through both cameras."""
    rng = np.random.default_rng(seed)
    pair = rig.pair(rect.left.name, rect.right.name)
    Z = rng.uniform(*depth_m, n)
    X = np.stack([rng.uniform(-0.8, 0.8, n) * Z, rng.uniform(-0.6, 0.6, n) * Z, Z], 1)
    uv_l = project_points(pair.left, X)
    uv_r = project_points(pair.right, X @ pair.R.T + pair.T)

    def inside(uv: np.ndarray, cam: CameraModel) -> np.ndarray:
        return (
            (uv[:, 0] >= 0)
            & (uv[:, 0] <= cam.width - 1)
            & (uv[:, 1] >= 0)
            & (uv[:, 1] <= cam.height - 1)
        )

    ok = inside(uv_l, pair.left) & inside(uv_r, pair.right)
    rl, rr = rectify_points(uv_l[ok], rect, "left"), rectify_points(uv_r[ok], rect, "right")
    rows = np.abs(rl[:, 1] - rr[:, 1])
    disparity = rl[:, 0] - rr[:, 0]
    error = np.abs(disparity - rect.disparity_from_depth((X[ok] @ rect.R1.T)[:, 2]))
    return RectificationCheck(
        points=int(ok.sum()),
        row_max_px=float(rows.max()),
        row_mean_px=float(rows.mean()),
        disparity_max_px=float(error.max()),
        disparity_px=disparity,
    )
