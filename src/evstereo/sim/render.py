"""Rendering synthetic stereo scenes: images, exact disparity, exposure blur, sub-frames.

For every pixel the renderer casts a ray through sub-pixel positions (``supersample`` x
``supersample`` per pixel), intersects it with the plane of every layer (vectorised numpy: the
ray-plane terms are linear in the pixel coordinates), keeps the front-most hit inside the
layer's shape (a z-buffer, so occlusion order is decided per pixel, slanted planes included),
and samples the layer's texture at the hit's plane coordinates (inverse mapping with
``cv2.remap``, bilinear, mirrored beyond the texture's edge).

* **Intensity** is the box-filtered mean of the sub-samples' linear radiance (anti-aliasing).
* **Depth and disparity** are *not* averaged: each pixel takes the front-most layer among its
  sub-samples and evaluates that layer's plane depth exactly at the pixel centre, so
  ``D = f·B / Z`` is exact for planes (a linear ramp for a slanted plane) and edges stay sharp
  (foreground wins at mixed pixels, at most half a pixel of dilation).

Photometry (:class:`Photometry`): layers hold linear radiance. The left (intensity) camera
records ``clip(gain_l · radiance)^(1 / gamma_l)`` in RGB; the right (event) camera sees the
linear luminance ``clip(gain_r · Y(radiance))`` (``Y`` the Rec. 709 weights) that the event
simulator's log response then takes. Blur is averaged in linear radiance before the response.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from evstereo.sim.rig import StereoRig
from evstereo.sim.scene import Scene
from evstereo.sim.textures import luminance

NEAR_M = 0.05
"""Hits nearer than this (metres) are ignored."""


@dataclass(frozen=True)
class Photometry:
    """Gain and response of the two cameras (see the module docstring).

    Args:
        left_gain: multiplies radiance before the left camera's response.
        left_gamma: the left camera's response is ``x^(1/left_gamma)`` (1 = linear).
        right_gain: multiplies luminance for the right (event) sensor; its response is linear.
    """

    left_gain: float = 0.9
    left_gamma: float = 2.2
    right_gain: float = 0.8

    def left_response(self, radiance: np.ndarray) -> np.ndarray:
        """Left camera values ``(..., 3)`` float32 in [0, 1] of linear radiance ``(..., 3)``."""
        x = np.clip(self.left_gain * radiance, 0.0, 1.0)
        return np.power(x, 1.0 / self.left_gamma).astype(np.float32)

    def right_response(self, lum: np.ndarray) -> np.ndarray:
        """Right sensor values (any shape) float32 in [0, 1] of linear luminance."""
        return np.clip(self.right_gain * lum, 0.0, 1.0).astype(np.float32)

    def left_as_right(self, left_rgb: np.ndarray) -> np.ndarray:
        """What the right sensor would read for the left camera's ``(..., 3)`` values:
        undo the left response and gain, take luminance, apply the right gain (exact where
        nothing clipped)."""
        radiance = np.power(np.clip(left_rgb, 0.0, 1.0), self.left_gamma) / self.left_gain
        return self.right_response(luminance(radiance))


@dataclass(frozen=True)
class ViewRender:
    """One camera's render at one time.

    Attributes:
        image: ``(H, W, 3)`` linear radiance (color render) or ``(H, W)`` linear luminance,
            float32, before the camera's gain and response.
        depth_m: ``(H, W)`` float64 depth of the front surface at the pixel centre (NaN: none).
        layer: ``(H, W)`` int16 index of the front layer (-1: none).
    """

    image: np.ndarray
    depth_m: np.ndarray
    layer: np.ndarray


def render_view(
    scene: Scene,
    rig: StereoRig,
    t_s: float,
    *,
    camera: str = "left",
    supersample: int = 3,
    color: bool = True,
) -> ViewRender:
    """Render one camera of ``rig`` at time ``t_s`` seconds.

    Args:
        scene: the scene.
        rig: the stereo rig (``H``, ``W``, intrinsics, baseline).
        t_s: time in seconds.
        camera: ``"left"`` or ``"right"`` (``baseline_m`` along +X).
        supersample: sub-samples per pixel side (1 = none).
        color: render RGB radiance; else linear luminance only (cheaper).

    Returns:
        a :class:`ViewRender`.

    Raises:
        ValueError: unknown camera or ``supersample < 1``.
    """
    if camera not in ("left", "right"):
        raise ValueError(f"camera must be 'left' or 'right', got {camera!r}")
    if supersample < 1:
        raise ValueError(f"supersample must be >= 1, got {supersample}")
    s = int(supersample)
    H, W = rig.height, rig.width
    cam_x = 0.0 if camera == "left" else rig.baseline_m
    origins, u_axes, v_axes = scene.posed_layers(t_s, cam_x)
    normals = np.cross(u_axes, v_axes)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)

    offsets = (np.arange(s) + 0.5) / s - 0.5
    xs = ((np.arange(W)[:, None] + offsets[None, :]).ravel() - rig.cx) / rig.focal_px
    ys = ((np.arange(H)[:, None] + offsets[None, :]).ravel() - rig.cy) / rig.focal_px
    dx = xs.astype(np.float32)[None, :]  # (1, W*s)
    dy = ys.astype(np.float32)[:, None]  # (H*s, 1)

    channels = 3 if color else 1
    zbuf = np.full((H * s, W * s), np.inf, np.float32)
    index = np.full((H * s, W * s), -1, np.int16)
    image = np.zeros((H * s, W * s, channels), np.float32)
    for i, layer in enumerate(scene.layers):
        o, u_ax, v_ax, n = origins[i], u_axes[i], v_axes[i], normals[i]
        box = _subsample_box(layer, o, u_ax, v_ax, rig, s)
        if box is None:
            continue
        rows, cols = slice(box[0], box[1]), slice(box[2], box[3])
        bx, by = dx[:, cols], dy[rows]
        zb = zbuf[rows, cols]  # views: writes go to the full buffers
        denom = bx * np.float32(n[0]) + by * np.float32(n[1]) + np.float32(n[2])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            z = np.float32(o @ n) / denom
        visible = (z > NEAR_M) & (z < zb)
        if not visible.any():
            continue
        du = bx * np.float32(u_ax[0]) + by * np.float32(u_ax[1]) + np.float32(u_ax[2])
        dv = bx * np.float32(v_ax[0]) + by * np.float32(v_ax[1]) + np.float32(v_ax[2])
        with np.errstate(invalid="ignore", over="ignore"):
            u = z * du - np.float32(o @ u_ax)
            v = z * dv - np.float32(o @ v_ax)
        if layer.shape != "full":
            a, b = layer.half_extent_m
            visible &= (np.abs(u) <= a) & (np.abs(v) <= b)  # the shape's bounding box
            if layer.shape != "rect":
                visible[visible] = layer.contains(u[visible], v[visible])
        if not visible.any():
            continue
        zb[visible] = z[visible]
        index[rows, cols][visible] = i
        texture = layer.texture if color else luminance(layer.texture)
        size = texture.shape[0]
        scale = np.float32(1.0 / layer.texel_m)
        map_x = np.where(visible, u * scale, 0).astype(np.float32)
        map_y = np.where(visible, v * scale, 0).astype(np.float32)
        map_x += np.float32(size / 2 - 0.5 - layer.texture_offset[0])
        map_y += np.float32(size / 2 - 0.5 - layer.texture_offset[1])
        sampled = cv2.remap(
            texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101
        )
        image[rows, cols][visible] = sampled.reshape(*visible.shape, channels)[visible]

    image = image.reshape(H, s, W, s, channels).mean(axis=(1, 3), dtype=np.float32)
    if not color:
        image = image[..., 0]

    # front-most layer among each pixel's sub-samples, its depth evaluated at the pixel centre
    blocks = zbuf.reshape(H, s, W, s).transpose(0, 2, 1, 3).reshape(H, W, s * s)
    front = np.argmin(blocks, axis=2)
    idx_blocks = index.reshape(H, s, W, s).transpose(0, 2, 1, 3).reshape(H, W, s * s)
    layer_px = np.take_along_axis(idx_blocks, front[..., None], axis=2)[..., 0]
    cx_ray = (np.arange(W, dtype=np.float64) - rig.cx) / rig.focal_px
    cy_ray = (np.arange(H, dtype=np.float64) - rig.cy) / rig.focal_px
    depth = np.full((H, W), np.nan)
    for i in np.unique(layer_px[layer_px >= 0]):
        n = normals[i]
        denom = cx_ray[None, :] * n[0] + cy_ray[:, None] * n[1] + n[2]
        sel = layer_px == i
        depth[sel] = (origins[i] @ n) / np.broadcast_to(denom, (H, W))[sel]
    return ViewRender(image=image, depth_m=depth, layer=layer_px.astype(np.int16))


def _subsample_box(
    layer, origin: np.ndarray, u_axis: np.ndarray, v_axis: np.ndarray, rig: StereoRig, s: int
) -> tuple[int, int, int, int] | None:
    """Sub-sample rows and columns ``(r0, r1, c0, c1)`` that can see a bounded layer (the
    projection of its bounding rectangle, a convex quadrilateral, plus a margin); the whole
    grid for unbounded layers or rectangles crossing the near plane; None when off-screen."""
    full = (0, rig.height * s, 0, rig.width * s)
    if layer.shape == "full":
        return full
    a, b = layer.half_extent_m
    signs = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], np.float64)
    corners = origin + (signs[:, :1] * a) * u_axis + (signs[:, 1:] * b) * v_axis  # (4, 3)
    if np.any(corners[:, 2] <= NEAR_M):
        return full
    x = rig.focal_px * corners[:, 0] / corners[:, 2] + rig.cx
    y = rig.focal_px * corners[:, 1] / corners[:, 2] + rig.cy
    c0 = max(0, int(np.floor((x.min() + 0.5) * s - 0.5)) - 1)
    c1 = min(rig.width * s, int(np.ceil((x.max() + 0.5) * s - 0.5)) + 2)
    r0 = max(0, int(np.floor((y.min() + 0.5) * s - 0.5)) - 1)
    r1 = min(rig.height * s, int(np.ceil((y.max() + 0.5) * s - 0.5)) + 2)
    if c1 <= c0 or r1 <= r0:
        return None
    return r0, r1, c0, c1


def disparity_of(depth_m: np.ndarray, rig: StereoRig) -> np.ndarray:
    """``(H, W)`` float32 disparity ``f·B / Z`` in pixels; NaN where the depth is NaN."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return (rig.focal_baseline / depth_m).astype(np.float32)


def max_image_speed_px_s(scene: Scene, rig: StereoRig, t0_s: float, t1_s: float) -> float:
    """Largest image-space speed (pixels per second) of any visible scene point in either
    camera over ``[t0_s, t1_s]`` (checked at 5 times, by finite differences of projected points
    spread over each layer: a grid over each object, image-grid rays for unbounded layers)."""
    best = 0.0
    dt = 1e-3
    grid = np.stack(
        np.meshgrid(np.linspace(0, rig.width - 1, 9), np.linspace(0, rig.height - 1, 7)), -1
    ).reshape(-1, 2)
    rays = np.column_stack(
        [
            (grid[:, 0] - rig.cx) / rig.focal_px,
            (grid[:, 1] - rig.cy) / rig.focal_px,
            np.ones(len(grid)),
        ]
    )
    for t in np.linspace(t0_s, t1_s, 5):
        for cam_x in (0.0, rig.baseline_m):
            origins, u_axes, v_axes = scene.posed_layers(t, cam_x)
            later_o, later_u, later_v = scene.posed_layers(t + dt, cam_x)
            for i, layer in enumerate(scene.layers):
                if layer.shape == "full":
                    n = np.cross(u_axes[i], v_axes[i])
                    with np.errstate(divide="ignore", invalid="ignore"):
                        z = (origins[i] @ n) / (rays @ n)
                    ok = (z > NEAR_M) & (z < 1e3)
                    points = z[ok, None] * rays[ok] - origins[i]
                    uv = np.column_stack([points @ u_axes[i], points @ v_axes[i]])
                else:
                    uv = layer.bounding_points()
                if not len(uv):
                    continue
                now = origins[i] + uv[:, :1] * u_axes[i] + uv[:, 1:] * v_axes[i]
                then = later_o[i] + uv[:, :1] * later_u[i] + uv[:, 1:] * later_v[i]
                ok = (now[:, 2] > NEAR_M) & (then[:, 2] > NEAR_M)
                p0 = rig.focal_px * now[ok, :2] / now[ok, 2:]
                p1 = rig.focal_px * then[ok, :2] / then[ok, 2:]
                inside = (np.abs(p0[:, 0]) < rig.width) & (np.abs(p0[:, 1]) < rig.height)
                if inside.any():
                    speed = np.linalg.norm(p1[inside] - p0[inside], axis=1) / dt
                    best = max(best, float(speed.max()))
    return best


def steps_for_motion(speed_px_s: float, interval_s: float, max_motion_px: float = 0.5) -> int:
    """Number of equal sub-steps that keep motion within ``max_motion_px`` per step.

    Examples:
        >>> steps_for_motion(100.0, 0.04)
        8
    """
    if interval_s <= 0:
        return 1
    return max(1, math.ceil(speed_px_s * interval_s / max_motion_px - 1e-9))
