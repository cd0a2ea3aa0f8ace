"""The rig description: camera models and the rigid transforms between them.

A :class:`Rig` holds named :class:`CameraModel` objects and extrinsics ``T_cam_i<-cam_j``
(4x4, homogeneous): a point ``X_j`` in camera ``j``'s frame is ``X_i = T @ X_j`` in camera
``i``'s frame. Transforms between any two cameras are found by chaining (and inverting) the stored
ones, so a DSEC file that stores ``T_10``, ``T_21``, ``T_32`` gives ``cam3 <- cam1`` directly.

Distortion models (names as Kalibr and ROS write them):

- ``"radtan"`` (alias ``"plumb_bob"``): OpenCV's Brown-Conrady model, coefficients
  ``(k1, k2, p1, p2[, k3[, k4, k5, k6[, s1, s2, s3, s4[, tx, ty]]]])``, i.e. 4, 5, 8, 12 or 14.
- ``"equidistant"`` (alias ``"fisheye"``): the Kannala-Brandt model of ``cv2.fisheye``,
  coefficients ``(k1, k2, k3, k4)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from evstereo.errors import CalibrationError

DISTORTION_ALIASES = {
    "radtan": "radtan",
    "plumb_bob": "radtan",
    "rational_polynomial": "radtan",
    "pinhole": "radtan",
    "none": "radtan",
    "equidistant": "equidistant",
    "fisheye": "equidistant",
    "kannala_brandt": "equidistant",
}
"""Accepted spellings of the two distortion models, mapped to the canonical name."""

RADTAN_COUNTS = (4, 5, 8, 12, 14)
EQUIDISTANT_COUNTS = (4,)


def _where(source: str) -> str:
    return f" in {source}" if source else ""


def check_rotation(R: object, what: str, source: str = "", tol: float = 1e-4) -> np.ndarray:
    """``R`` as a float64 ``(3, 3)`` rotation matrix.

    Raises:
        CalibrationError: the shape is not 3x3, ``R @ R.T`` differs from the identity by more
            than ``tol``, or ``det(R)`` is not +1.
    """
    array = np.asarray(R, dtype=np.float64)
    if array.shape != (3, 3):
        raise CalibrationError(
            f"{what}{_where(source)} must be a 3x3 rotation, got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise CalibrationError(f"{what}{_where(source)} holds NaN or infinite values")
    error = float(np.abs(array @ array.T - np.eye(3)).max())
    det = float(np.linalg.det(array))
    if error > tol or abs(det - 1.0) > 10 * tol:
        raise CalibrationError(
            f"{what}{_where(source)} is not a rotation: |R R^T - I| = {error:.2e}, det = {det:.6f} "
            "(expected an orthonormal matrix with determinant +1)"
        )
    return array


def check_transform(T: object, what: str, source: str = "") -> np.ndarray:
    """``T`` as a float64 ``(4, 4)`` rigid transform ``[[R, t], [0, 0, 0, 1]]``.

    Raises:
        CalibrationError: wrong shape, last row not ``[0, 0, 0, 1]``, or ``R`` not a rotation.
    """
    array = np.asarray(T, dtype=np.float64)
    if array.shape != (4, 4):
        raise CalibrationError(
            f"{what}{_where(source)} must be a 4x4 transform, got shape {array.shape}"
        )
    if not np.allclose(array[3], (0.0, 0.0, 0.0, 1.0), atol=1e-9):
        raise CalibrationError(
            f"{what}{_where(source)} must end with the row [0, 0, 0, 1], got {array[3].tolist()}"
        )
    check_rotation(array[:3, :3], f"{what} (rotation part)", source)
    if not np.all(np.isfinite(array[:3, 3])):
        raise CalibrationError(f"{what}{_where(source)} has a non-finite translation")
    return array


def make_transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The 4x4 transform ``[[R, t], [0, 0, 0, 1]]`` from a ``(3, 3)`` rotation and ``(3,)`` translation."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t, dtype=np.float64).reshape(3)
    return T


def invert_transform(T: np.ndarray) -> np.ndarray:
    """The inverse of a 4x4 rigid transform (``T_j<-i`` from ``T_i<-j``)."""
    R, t = T[:3, :3], T[:3, 3]
    return make_transform(R.T, -R.T @ t)


@dataclass(frozen=True, eq=False)
class CameraModel:
    """One pinhole camera with lens distortion.

    Args:
        name: the camera's name in its rig (``"cam1"``, ``"left"``).
        width: image columns of the raw sensor, pixels.
        height: image rows of the raw sensor, pixels.
        K: ``(3, 3)`` intrinsic matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
        distortion_model: ``"radtan"`` or ``"equidistant"`` (aliases ``"plumb_bob"``,
            ``"fisheye"`` are accepted and stored under the canonical name).
        distortion: the model's coefficients, float64 ``(n,)`` (see the module docstring).
        source: the file it was read from, for messages.

    Raises:
        CalibrationError: a size that is not positive, ``K`` that is not an upper-triangular
            3x3 matrix with positive focal lengths, an unknown model or a wrong number of
            coefficients.
    """

    name: str
    width: int
    height: int
    K: np.ndarray
    distortion_model: str = "radtan"
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(4))
    source: str = ""

    def __post_init__(self) -> None:
        where = f"camera '{self.name}'{_where(self.source)}"
        try:
            width, height = int(self.width), int(self.height)
        except (TypeError, ValueError) as exc:
            raise CalibrationError(f"resolution of {where} must be two integers") from exc
        if width <= 0 or height <= 0:
            raise CalibrationError(
                f"resolution of {where} must be positive, got width={width}, height={height}"
            )
        K = np.asarray(self.K, dtype=np.float64)
        if K.shape != (3, 3):
            raise CalibrationError(f"K of {where} must be 3x3, got shape {K.shape}")
        if not np.all(np.isfinite(K)):
            raise CalibrationError(f"K of {where} holds NaN or infinite values")
        if K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], (0, 0, 1)) or K[1, 0] != 0:
            raise CalibrationError(
                f"K of {where} must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, "
                f"got {K.tolist()}"
            )
        model = DISTORTION_ALIASES.get(str(self.distortion_model).lower())
        if model is None:
            raise CalibrationError(
                f"distortion model of {where} must be one of {sorted(DISTORTION_ALIASES)}, "
                f"got {self.distortion_model!r}"
            )
        coeffs = np.asarray(self.distortion, dtype=np.float64).reshape(-1)
        counts = RADTAN_COUNTS if model == "radtan" else EQUIDISTANT_COUNTS
        if coeffs.size not in counts:
            raise CalibrationError(
                f"distortion coefficients of {where} ({model}) must number "
                f"{' or '.join(map(str, counts))}, got {coeffs.size}"
            )
        if not np.all(np.isfinite(coeffs)):
            raise CalibrationError(
                f"distortion coefficients of {where} hold NaN or infinite values"
            )
        object.__setattr__(self, "width", width)
        object.__setattr__(self, "height", height)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "distortion_model", model)
        object.__setattr__(self, "distortion", coeffs)

    @property
    def size(self) -> tuple[int, int]:
        """``(height, width)`` of the raw image."""
        return self.height, self.width

    @property
    def is_fisheye(self) -> bool:
        return self.distortion_model == "equidistant"

    def __repr__(self) -> str:
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        return (
            f"CameraModel({self.name!r}, HxW {self.height}x{self.width}, f=({fx:.1f}, {fy:.1f}), "
            f"c=({cx:.1f}, {cy:.1f}), {self.distortion_model} {np.round(self.distortion, 4).tolist()})"
        )


@dataclass(frozen=True, eq=False)
class StereoPair:
    """Two cameras of a rig and the transform between them.

    ``R`` ``(3, 3)`` and ``T`` ``(3,)`` take a point from the left camera's frame to the right
    camera's frame, ``X_right = R @ X_left + T`` (the convention of ``cv2.stereoCalibrate`` and
    ``cv2.stereoRectify``). ``T`` is in the unit of the calibration (metres for DSEC and Kalibr).
    """

    left: CameraModel
    right: CameraModel
    R: np.ndarray
    T: np.ndarray

    @property
    def baseline(self) -> float:
        """Distance between the two optical centres, in the calibration's unit."""
        return float(np.linalg.norm(self.T))


@dataclass(frozen=True, eq=False)
class Rig:
    """Named cameras and the extrinsics between them.

    Args:
        cameras: name -> :class:`CameraModel`.
        extrinsics: ``(i, j)`` -> ``(4, 4)`` transform ``T_cam_i<-cam_j``. The graph they form
            must connect every pair asked for by :meth:`transform`.
        default_pair: ``(left, right)`` names used when a caller names none: for DSEC the
            intensity-event pair ``("cam1", "cam3")``.
        source: the file it was read from, for messages.

    Raises:
        CalibrationError: an extrinsic names an unknown camera or is not a rigid transform.

    Examples:
        >>> import numpy as np
        >>> K = np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1]])
        >>> a, b = CameraModel("a", 64, 48, K), CameraModel("b", 64, 48, K)
        >>> T_ba = make_transform(np.eye(3), [-0.1, 0, 0])
        >>> rig = Rig({"a": a, "b": b}, {("b", "a"): T_ba}, default_pair=("a", "b"))
        >>> round(rig.pair().baseline, 3), float(rig.transform("a", "b")[0, 3])
        (0.1, 0.1)
    """

    cameras: Mapping[str, CameraModel]
    extrinsics: Mapping[tuple[str, str], np.ndarray]
    default_pair: tuple[str, str] | None = None
    source: str = ""

    def __post_init__(self) -> None:
        cameras = dict(self.cameras)
        if not cameras:
            raise CalibrationError(f"the calibration{_where(self.source)} describes no camera")
        checked: dict[tuple[str, str], np.ndarray] = {}
        for (i, j), T in self.extrinsics.items():
            for name in (i, j):
                if name not in cameras:
                    raise CalibrationError(
                        f"extrinsic T_{i}<-{j}{_where(self.source)} names camera '{name}', which "
                        f"is not among {sorted(cameras)}"
                    )
            checked[(i, j)] = check_transform(T, f"extrinsic T_{i}<-{j}", self.source)
        if self.default_pair is not None:
            for name in self.default_pair:
                if name not in cameras:
                    raise CalibrationError(f"default pair names unknown camera '{name}'")
        object.__setattr__(self, "cameras", cameras)
        object.__setattr__(self, "extrinsics", checked)

    @property
    def names(self) -> list[str]:
        return list(self.cameras)

    def camera(self, name: str) -> CameraModel:
        """The camera called ``name``.

        Raises:
            CalibrationError: no such camera (the message lists the known ones).
        """
        if name not in self.cameras:
            raise CalibrationError(
                f"no camera '{name}' in the calibration{_where(self.source)}; it has "
                f"{sorted(self.cameras)}"
            )
        return self.cameras[name]

    def transform(self, to: str, frm: str) -> np.ndarray:
        """``T_to<-frm`` ``(4, 4)``, chaining and inverting stored extrinsics as needed.

        Raises:
            CalibrationError: unknown camera, or no chain of extrinsics connects the two.
        """
        self.camera(to)
        self.camera(frm)
        # Breadth-first search over the (undirected) graph of stored transforms.
        edges: dict[str, list[tuple[str, np.ndarray]]] = {n: [] for n in self.cameras}
        for (i, j), T in self.extrinsics.items():
            edges[j].append((i, T))  # T_i<-j takes j to i
            edges[i].append((j, invert_transform(T)))
        best: dict[str, np.ndarray] = {frm: np.eye(4)}  # T_node<-frm
        queue = [frm]
        while queue:
            node = queue.pop(0)
            for nxt, T in edges[node]:
                if nxt not in best:
                    best[nxt] = T @ best[node]
                    queue.append(nxt)
        if to not in best:
            raise CalibrationError(
                f"no chain of extrinsics{_where(self.source)} connects camera '{frm}' to '{to}'"
            )
        return best[to]

    def pair(self, left: str | None = None, right: str | None = None) -> StereoPair:
        """The :class:`StereoPair` ``(left, right)``; names default to :attr:`default_pair`.

        Raises:
            CalibrationError: a name is missing and the rig has no default pair, or the two
                names are the same camera.
        """
        if left is None or right is None:
            if self.default_pair is None:
                raise CalibrationError(
                    f"name the left and right cameras (the calibration{_where(self.source)} has "
                    f"{sorted(self.cameras)} and no default pair)"
                )
            left = self.default_pair[0] if left is None else left
            right = self.default_pair[1] if right is None else right
        if left == right:
            raise CalibrationError(f"left and right camera must differ, got '{left}' twice")
        T = self.transform(right, left)
        return StereoPair(self.camera(left), self.camera(right), T[:3, :3].copy(), T[:3, 3].copy())

    def __repr__(self) -> str:
        return (
            f"Rig({sorted(self.cameras)}, default_pair={self.default_pair}, source={self.source!r})"
        )
