"""Rectifying a frame camera and an event camera onto one rectified pair.

The two cameras may have different resolutions, fields of view and distortion models. Both
rectified views share one size ``(H, W)`` and one intrinsic matrix ``K``, so a point at depth
``Z`` (in the rectified left frame) is at ``x_r = x_l - d`` with ``d = f * B / Z >= 0`` and
``y_r = y_l`` (the conventions of ``docs/conventions.md``). A rig whose event camera sits on the
left is rectified with the physical roles and both views mirrored (``rectify_pair(swap=True)``).

Two kinds of map, named by their direction:

- :func:`image_backward_map`: for each *rectified* pixel, the *raw* position to sample it from
  (what ``cv2.remap`` needs; used for images by :func:`rectify_image`).
- :func:`~evstereo.rig.event_maps.event_forward_map`: for each *raw* sensor pixel, its
  *rectified* position (a lookup table like DSEC's ``rectify_map.h5``; used for events by
  :func:`~evstereo.rig.event_maps.rectify_events`). The event side lives in
  :mod:`evstereo.rig.event_maps`; its names stay importable from this module.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from evstereo.errors import CalibrationError, ShapeError
from evstereo.rig.calibration import CameraModel, Rig, StereoPair

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)


@dataclass(frozen=True, eq=False)
class StereoRectification:
    """A rectified stereo pair: both views ``height`` x ``width`` with intrinsics ``K``.

    Attributes:
        left, right: the raw camera models.
        height, width: rectified image size, pixels.
        K: ``(3, 3)`` float64 rectified intrinsics shared by both views.
        R1, R2: ``(3, 3)`` rotations from each raw camera frame to its rectified frame.
        P1, P2: ``(3, 4)`` projections of the rectified views in the rectified left frame;
            ``P2[0, 3] = -f * baseline``.
        Q: ``(4, 4)`` disparity-to-depth matrix (``cv2.reprojectImageTo3D``), ``d = x_l - x_r``.
        baseline: distance between the optical centres (> 0), in the calibration's unit.
        mirrored: both views are mirrored horizontally (``rectify_pair(swap=True)``: the event
            camera sits physically left of the intensity camera); ``K[0, 0] = -f`` then.
    """

    left: CameraModel
    right: CameraModel
    height: int
    width: int
    K: np.ndarray
    R1: np.ndarray
    R2: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Q: np.ndarray
    baseline: float
    mirrored: bool = False

    @property
    def focal_px(self) -> float:
        """The rectified focal length, pixels (positive, also for a mirrored pair)."""
        return abs(float(self.K[0, 0]))

    @property
    def size(self) -> tuple[int, int]:
        """``(height, width)`` of the rectified views."""
        return self.height, self.width

    def unmirror(self, array: np.ndarray, axis: int = -1) -> np.ndarray:
        """Map a disparity (or image) of a rectified view back to the unmirrored view.

        For a mirrored pair (``swap=True``) the columns are reversed, ``out[..., x] =
        array[..., W - 1 - x]``: a disparity ``d`` at column ``x`` of the unmirrored intensity
        view says that the event camera (on the left) sees the point at ``x + d`` of its own
        unmirrored rectified view. Otherwise ``array`` is returned as it is.

        Args:
            array: e.g. ``(H, W)`` or ``(N, H, W)`` disparities, or an ``(H, W, 3)`` image.
            axis: the column axis, of length ``W`` (-1; 1 for ``(H, W, 3)`` images).

        Returns:
            The same shape and dtype (a view).

        Raises:
            ShapeError: ``axis`` does not have the rectified width.
        """
        array = np.asarray(array)
        if array.ndim == 0 or array.shape[axis] != self.width:
            raise ShapeError(
                f"expected {self.width} columns (the rectified width) on axis {axis}, "
                f"got shape {array.shape}"
            )
        return np.flip(array, axis=axis) if self.mirrored else array

    def view(self, side: str) -> tuple[CameraModel, np.ndarray, np.ndarray]:
        """``(camera, R, P)`` of ``side`` (``"left"`` or ``"right"``)."""
        if side == "left":
            return self.left, self.R1, self.P1
        if side == "right":
            return self.right, self.R2, self.P2
        raise ValueError(f"side must be 'left' or 'right', got {side!r}")

    def disparity_from_depth(self, depth: np.ndarray) -> np.ndarray:
        """Disparity ``f * B / Z`` in pixels for depth ``Z`` (any shape, rectified left frame)."""
        return self.focal_px * self.baseline / np.asarray(depth, dtype=np.float64)


def undistort_points(
    camera: CameraModel,
    points: np.ndarray,
    R: np.ndarray | None = None,
    P: np.ndarray | None = None,
) -> np.ndarray:
    """Undistort raw pixel positions, optionally rotate by ``R`` and project by ``P``.

    Args:
        camera: the raw camera.
        points: ``(N, 2)`` raw pixel positions ``(x, y)``.
        R: ``(3, 3)`` rotation into the rectified frame, or None.
        P: ``(3, 3)`` or ``(3, 4)`` projection; None returns normalised coordinates.

    Returns:
        ``(N, 2)`` float64 positions.
    """
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 1, 2))
    if pts.shape[0] == 0:
        return np.zeros((0, 2))
    R_ = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
    P_ = np.eye(3) if P is None else np.asarray(P, dtype=np.float64)
    if camera.is_fisheye:
        out = cv2.fisheye.undistortPoints(
            pts, camera.K, camera.distortion, R=R_, P=P_, criteria=_UNDISTORT_CRITERIA
        )
    else:
        out = cv2.undistortPoints(
            pts, camera.K, camera.distortion, R=R_, P=P_, criteria=_UNDISTORT_CRITERIA
        )
    return out.reshape(-1, 2)


def _border_points(camera: CameraModel, n: int = 64) -> dict[str, np.ndarray]:
    """``(n, 2)`` raw positions along each image edge (pixel-centre convention)."""
    w, h = camera.width - 1.0, camera.height - 1.0
    s = np.linspace(0.0, 1.0, n)
    return {
        "left": np.stack([np.zeros(n), s * h], 1),
        "right": np.stack([np.full(n, w), s * h], 1),
        "top": np.stack([s * w, np.zeros(n)], 1),
        "bottom": np.stack([s * w, np.full(n, h)], 1),
    }


def _rectified_rectangles(camera: CameraModel, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inner and outer rectangles ``[x0, y0, x1, y1]`` of a camera's image in normalised
    rectified coordinates: inside the inner one every point is seen, the outer one holds all."""
    edges = {k: undistort_points(camera, v, R) for k, v in _border_points(camera).items()}
    allpts = np.concatenate(list(edges.values()))
    outer = np.array([*allpts.min(0), *allpts.max(0)])
    inner = np.array(
        [
            edges["left"][:, 0].max(),
            edges["top"][:, 1].max(),
            edges["right"][:, 0].min(),
            edges["bottom"][:, 1].min(),
        ]
    )
    return inner, outer


def _rectifying_rotations(pair: StereoPair) -> tuple[np.ndarray, np.ndarray]:
    # The rotations of cv2.stereoRectify depend only on R and T, so intrinsics and size passed
    # here do not matter; the shared K is chosen below for the two different sensors.
    K = np.array([[1.0, 0, 0.5], [0, 1.0, 0.5], [0, 0, 1]])
    R1, R2, *_ = cv2.stereoRectify(
        K,
        np.zeros(4),
        K,
        np.zeros(4),
        (2, 2),
        pair.R,
        pair.T.reshape(3, 1),
        flags=cv2.CALIB_ZERO_DISPARITY,
        alpha=-1,
    )
    return np.asarray(R1, dtype=np.float64), np.asarray(R2, dtype=np.float64)


def mirror_matrix(width: int) -> np.ndarray:
    """``(3, 3)`` homography of a horizontal mirror of a ``width``-column image,
    ``x' = width - 1 - x`` (pixel-centre convention), ``y' = y``."""
    return np.array([[-1.0, 0.0, width - 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def _reversed(pair: StereoPair) -> StereoPair:
    """The same two cameras with the roles of left and right exchanged."""
    R = pair.R.T
    return StereoPair(pair.right, pair.left, R, -R @ pair.T.reshape(3))


def rectify_pair(
    rig: Rig | StereoPair,
    left: str | None = None,
    right: str | None = None,
    *,
    size: tuple[int, int] | None = None,
    alpha: float = 0.0,
    swap: bool = False,
) -> StereoRectification:
    """Rectify the pair ``(left, right)`` of ``rig`` onto two views of one size.

    Args:
        rig: the rig (or an already chosen :class:`StereoPair`).
        left, right: camera names; default to the rig's default pair (DSEC: cam1, cam3).
            ``left`` is the intensity camera, ``right`` the event camera.
        size: ``(H, W)`` of the rectified views; default: the right (event) camera's size.
        alpha: 0 keeps only the region both cameras see fully (no invalid pixels, views
            cropped), 1 keeps every source pixel of both cameras (black borders); in between
            interpolates, as in ``cv2.stereoRectify``.
        swap: the event camera (``right``) sits physically *left* of the intensity camera.
            The pair is rectified with the physical roles and both views are then mirrored
            horizontally (``x' = W - 1 - x``), so the intensity camera becomes the left view
            and the event camera the right one, with ``x_r = x_l - d``, ``d >= 0``, as
            everywhere else. The mirror is folded into ``K`` (``K[0, 0] < 0``), so images,
            events and points go through the ordinary maps; a disparity predicted on the
            mirrored pair maps back with :meth:`StereoRectification.unmirror`.

    Returns:
        The :class:`StereoRectification`. The rotations come from ``cv2.stereoRectify``
        (``CALIB_ZERO_DISPARITY``); the shared ``K`` is fitted to both sensors' rectified
        footprints, which ``cv2.stereoRectify`` cannot do for two different resolutions.

    Raises:
        CalibrationError: the cameras are one above the other (vertical stereo), the right
            camera sits left of the left one without ``swap`` (pass ``swap=True``), or
            ``swap`` is given for a right camera that already sits on the right.
        ValueError: ``alpha`` outside [0, 1] or a non-positive size.
    """
    pair = rig if isinstance(rig, StereoPair) else rig.pair(left, right)
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    H, W = (pair.right.height, pair.right.width) if size is None else (int(size[0]), int(size[1]))
    if H <= 0 or W <= 0:
        raise ValueError(f"rectified size must be positive, got HxW {H}x{W}")
    T = pair.T.reshape(3)
    if abs(T[0]) < abs(T[1]):
        raise CalibrationError(
            f"cameras '{pair.left.name}' and '{pair.right.name}' are offset mostly vertically "
            f"(T = {np.round(T, 4).tolist()}); evstereo rectifies horizontal pairs only"
        )
    if T[0] > 0 and not swap:
        raise CalibrationError(
            f"camera '{pair.right.name}' is left of '{pair.left.name}' (T_x = {T[0]:.4f} > 0); "
            "keep the intensity camera as left and the event camera as right and mirror the "
            "views: pass swap=True (on the command line `evstereo rectify --swap`)"
        )
    if T[0] < 0 and swap:
        raise CalibrationError(
            f"swap was asked for, but camera '{pair.right.name}' is already right of "
            f"'{pair.left.name}' (T_x = {T[0]:.4f} < 0); drop swap (--swap)"
        )
    if not swap:
        return _rectify_horizontal(pair, H, W, alpha)
    physical = _rectify_horizontal(_reversed(pair), H, W, alpha)
    K = mirror_matrix(W) @ physical.K
    P1 = np.hstack([K, np.zeros((3, 1))])
    P2 = K @ np.hstack([np.eye(3), np.array([[physical.baseline], [0.0], [0.0]])])
    f, cx, cy = physical.focal_px, K[0, 2], K[1, 2]
    Q = np.array(
        [[-1.0, 0, 0, cx], [0, 1.0, 0, -cy], [0, 0, 0, f], [0, 0, 1.0 / physical.baseline, 0]]
    )
    return StereoRectification(
        pair.left, pair.right, H, W, K, physical.R2, physical.R1, P1, P2, Q,
        physical.baseline, mirrored=True,
    )  # fmt: skip


def _rectify_horizontal(pair: StereoPair, H: int, W: int, alpha: float) -> StereoRectification:
    """:func:`rectify_pair` of a pair whose right camera sits on the right (``T_x < 0``)."""
    T = pair.T.reshape(3)
    R1, R2 = _rectifying_rotations(pair)
    in1, out1 = _rectified_rectangles(pair.left, R1)
    in2, out2 = _rectified_rectangles(pair.right, R2)
    inner = np.array(
        [max(in1[0], in2[0]), max(in1[1], in2[1]), min(in1[2], in2[2]), min(in1[3], in2[3])]
    )
    outer = np.array(
        [min(out1[0], out2[0]), min(out1[1], out2[1]), max(out1[2], out2[2]), max(out1[3], out2[3])]
    )
    if inner[2] <= inner[0] or inner[3] <= inner[1]:
        raise CalibrationError(
            f"the rectified fields of view of '{pair.left.name}' and '{pair.right.name}' do not "
            "overlap; check the extrinsics"
        )

    def fit(rect: np.ndarray, cover: bool) -> tuple[float, float, float]:
        du, dv = rect[2] - rect[0], rect[3] - rect[1]
        f = max(W / du, H / dv) if cover else min(W / du, H / dv)
        cx = (W - 1) / 2.0 - f * (rect[0] + rect[2]) / 2.0
        cy = (H - 1) / 2.0 - f * (rect[1] + rect[3]) / 2.0
        return f, cx, cy

    f0, cx0, cy0 = fit(inner, cover=True)
    f1, cx1, cy1 = fit(outer, cover=False)
    f = f0 + alpha * (f1 - f0)
    cx = cx0 + alpha * (cx1 - cx0)
    cy = cy0 + alpha * (cy1 - cy0)
    K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    baseline = float(np.linalg.norm(T))
    P1 = np.hstack([K, np.zeros((3, 1))])
    P2 = P1.copy()
    P2[0, 3] = -f * baseline
    Q = np.array([[1.0, 0, 0, -cx], [0, 1.0, 0, -cy], [0, 0, 0, f], [0, 0, 1.0 / baseline, 0]])
    return StereoRectification(pair.left, pair.right, H, W, K, R1, R2, P1, P2, Q, baseline)


def rectify_points(points: np.ndarray, rectification: StereoRectification, side: str) -> np.ndarray:
    """Rectified positions of raw pixel positions of one view.

    Args:
        points: ``(N, 2)`` raw ``(x, y)`` of the ``side`` camera, pixels.
        side: ``"left"`` or ``"right"``.

    Returns:
        ``(N, 2)`` float64 rectified positions (they may fall outside the rectified image).
    """
    camera, R, P = rectification.view(side)
    return undistort_points(camera, points, R, P)


# --- images: backward maps -----------------------------------------------------------------


def image_backward_map(rectification: StereoRectification, side: str = "left") -> np.ndarray:
    """Backward map of one view: for each *rectified* pixel, its *raw* source position.

    Returns:
        ``(H, W, 2)`` float32 raw ``(x, y)`` per rectified pixel (``H, W`` the rectified size),
        ready for ``cv2.remap(raw, map[..., 0], map[..., 1], ...)``.
    """
    camera, R, P = rectification.view(side)
    size = (rectification.width, rectification.height)
    if camera.is_fisheye:
        mx, my = cv2.fisheye.initUndistortRectifyMap(
            camera.K, camera.distortion, R, P[:, :3], size, cv2.CV_32FC1
        )
    else:
        mx, my = cv2.initUndistortRectifyMap(
            camera.K, camera.distortion, R, P[:, :3], size, cv2.CV_32FC1
        )
    return np.stack([mx, my], axis=-1)


def rectify_image(
    image: np.ndarray,
    rectification: StereoRectification,
    side: str = "left",
    *,
    backward_map: np.ndarray | None = None,
) -> np.ndarray:
    """Resample a raw image of ``side`` onto its rectified view (bilinear; outside = 0).

    Args:
        image: ``(h, w)`` or ``(h, w, C)`` raw image of the ``side`` camera (any dtype
            cv2.remap takes; float32 in [0, 1] by the project's convention).
        backward_map: a precomputed :func:`image_backward_map`, to save recomputing it.

    Returns:
        ``(H, W)`` or ``(H, W, C)`` rectified image, same dtype.

    Raises:
        ShapeError: the image size is not the camera's.
    """
    camera, _, _ = rectification.view(side)
    image = np.asarray(image)
    if image.shape[:2] != camera.size:
        raise ShapeError(
            f"the {side} image must be {camera.height}x{camera.width} (camera '{camera.name}'), "
            f"got {image.shape[0]}x{image.shape[1]}"
        )
    mapping = image_backward_map(rectification, side) if backward_map is None else backward_map
    return cv2.remap(
        image,
        mapping[..., 0],
        mapping[..., 1],
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )


_EVENT_NAMES = (
    "ForwardMap",
    "RectifiedEvents",
    "event_forward_map",
    "read_dsec_rectify_map",
    "rectify_events",
)


def __getattr__(name: str) -> object:
    # The event maps moved to evstereo.rig.event_maps, which imports this module.
    if name in _EVENT_NAMES:
        from evstereo.rig import event_maps

        return getattr(event_maps, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
