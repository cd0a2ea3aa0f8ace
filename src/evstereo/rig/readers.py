"""Calibration readers: DSEC ``cam_to_cam.yaml``, Kalibr camchains, OpenCV stereo files.

:func:`read_rig` looks at a file's content and calls the right reader. Every reader returns a
:class:`~evstereo.rig.calibration.Rig` and raises :class:`~evstereo.errors.CalibrationError`
naming the field and the file when something is missing or inconsistent.

Formats:

- **DSEC** (``calibration/cam_to_cam.yaml``): ``intrinsics: {camN: {camera_matrix: [fx, fy,
  cx, cy], distortion_model, distortion_coeffs, resolution: [w, h]}, camRectN: ...}`` and
  ``extrinsics: {T_10, T_21, T_32, R_rectN}``; ``T_ij`` is ``cam_i <- cam_j``. The rectified
  ``camRectN`` entries are skipped. Default pair: ``("cam1", "cam3")``, left RGB with right event
  camera.
- **Kalibr** camchain: ``camN: {camera_model: pinhole, intrinsics: [fu, fv, pu, pv],
  distortion_model: radtan | equidistant, distortion_coeffs, resolution: [w, h], T_cn_cnm1}``
  (``T_cn_cnm1`` of ``camN`` is ``camN <- cam(N-1)``). Default pair: ``("cam0", "cam1")``.
- **OpenCV** stereo calibration, FileStorage YAML/XML, plain YAML or ``.npz``, with ``K1, D1,
  K2, D2, R, T`` (aliases: ``M1``/``cameraMatrix1``/``camera_matrix1``/``mtx1``,
  ``dist1``/``distCoeffs1``/``dist_coeffs1``/``distortion1``, ``rotation``, ``translation``) and
  an image size (``image_size``/``imageSize``/``size``: ``[w, h]``, or per camera
  ``image_size1``/``image_size2``, or ``width``/``height``). ``R, T`` take camera 1 to
  camera 2 (``cv2.stereoCalibrate``). Optional ``distortion_model`` (or ``fisheye: 1``).
  Cameras are named ``"left"`` and ``"right"``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from evstereo.errors import CalibrationError, FormatError, UnknownFormatError
from evstereo.rig.calibration import CameraModel, Rig, check_rotation, make_transform

PathLike = str | os.PathLike[str]


def _require(mapping: Mapping[str, Any], key: str, what: str, source: str) -> Any:
    if not isinstance(mapping, Mapping) or key not in mapping:
        raise CalibrationError(f"{what}: missing field '{key}' in {source}")
    return mapping[key]


def _vector(value: Any, n: int | None, what: str, source: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{what} in {source} must be numbers, got {value!r}") from exc
    if n is not None and array.size != n:
        raise CalibrationError(f"{what} in {source} must hold {n} numbers, got {array.size}")
    return array


def _resolution(value: Any, what: str, source: str) -> tuple[int, int]:
    """``(width, height)`` from a ``[w, h]`` field."""
    wh = _vector(value, 2, what, source)
    if np.any(wh <= 0) or np.any(wh != np.round(wh)):
        raise CalibrationError(
            f"{what} in {source} must be two positive integers [w, h], got {wh.tolist()}"
        )
    return int(wh[0]), int(wh[1])


def _k_from_four(values: Any, what: str, source: str) -> np.ndarray:
    fx, fy, cx, cy = _vector(values, 4, what, source)
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


# --- DSEC --------------------------------------------------------------------------------------


def read_dsec(path: PathLike) -> Rig:
    """A :class:`Rig` from DSEC's ``cam_to_cam.yaml`` (see the module docstring).

    Raises:
        CalibrationError: a missing or malformed field (named in the message).
    """
    source = str(path)
    data = _load_yaml(path)
    return _dsec_from_dict(data, source)


def _dsec_from_dict(data: Mapping[str, Any], source: str) -> Rig:
    intrinsics = _require(data, "intrinsics", "DSEC calibration", source)
    extrinsics = _require(data, "extrinsics", "DSEC calibration", source)
    cameras: dict[str, CameraModel] = {}
    for name, entry in intrinsics.items():
        if not re.fullmatch(r"cam\d+", str(name)):
            continue  # camRectN: already rectified views
        where = f"intrinsics.{name}"
        width, height = _resolution(
            _require(entry, "resolution", where, source), f"{where}.resolution", source
        )
        cameras[name] = CameraModel(
            name=name,
            width=width,
            height=height,
            K=_k_from_four(
                _require(entry, "camera_matrix", where, source), f"{where}.camera_matrix", source
            ),
            distortion_model=str(entry.get("distortion_model", "radtan")),
            distortion=_vector(
                _require(entry, "distortion_coeffs", where, source),
                None,
                f"{where}.distortion_coeffs",
                source,
            ),
            source=source,
        )
    if not cameras:
        raise CalibrationError(f"DSEC calibration {source} has no raw camera (intrinsics.camN)")
    transforms: dict[tuple[str, str], np.ndarray] = {}
    for key, value in extrinsics.items():
        match = re.fullmatch(r"T_(\d)(\d)", str(key))
        if match:
            transforms[(f"cam{match[1]}", f"cam{match[2]}")] = _matrix(
                value, (4, 4), f"extrinsics.{key}", source
            )
    pair = ("cam1", "cam3") if {"cam1", "cam3"} <= cameras.keys() else None
    return Rig(cameras, transforms, default_pair=pair, source=source)


# --- Kalibr ------------------------------------------------------------------------------------


def read_kalibr(path: PathLike) -> Rig:
    """A :class:`Rig` from a Kalibr camchain YAML (see the module docstring).

    Raises:
        CalibrationError: a missing or malformed field, or a camera model other than pinhole.
    """
    source = str(path)
    return _kalibr_from_dict(_load_yaml(path), source)


def _kalibr_from_dict(data: Mapping[str, Any], source: str) -> Rig:
    names = sorted((k for k in data if re.fullmatch(r"cam\d+", str(k))), key=lambda k: int(k[3:]))
    if not names:
        raise CalibrationError(f"Kalibr camchain {source} has no camN entry")
    cameras: dict[str, CameraModel] = {}
    transforms: dict[tuple[str, str], np.ndarray] = {}
    for index, name in enumerate(names):
        entry = data[name]
        model = str(entry.get("camera_model", "pinhole")) if isinstance(entry, Mapping) else ""
        if model != "pinhole":
            raise CalibrationError(
                f"{name}.camera_model in {source} must be 'pinhole' (with radtan or equidistant "
                f"distortion), got {model!r}"
            )
        width, height = _resolution(
            _require(entry, "resolution", name, source), f"{name}.resolution", source
        )
        cameras[name] = CameraModel(
            name=name,
            width=width,
            height=height,
            K=_k_from_four(
                _require(entry, "intrinsics", name, source), f"{name}.intrinsics", source
            ),
            distortion_model=str(_require(entry, "distortion_model", name, source)),
            distortion=_vector(
                _require(entry, "distortion_coeffs", name, source),
                None,
                f"{name}.distortion_coeffs",
                source,
            ),
            source=source,
        )
        if index > 0:
            previous = names[index - 1]
            T = _require(entry, "T_cn_cnm1", name, source)
            transforms[(name, previous)] = _matrix(T, (4, 4), f"{name}.T_cn_cnm1", source)
    pair = (names[0], names[1]) if len(names) >= 2 else None
    return Rig(cameras, transforms, default_pair=pair, source=source)


# --- OpenCV ------------------------------------------------------------------------------------

_ALIASES: dict[str, tuple[str, ...]] = {
    "K1": ("K1", "M1", "cameraMatrix1", "camera_matrix1", "mtx1", "K_1"),
    "K2": ("K2", "M2", "cameraMatrix2", "camera_matrix2", "mtx2", "K_2"),
    "D1": ("D1", "dist1", "distCoeffs1", "dist_coeffs1", "distortion1", "D_1"),
    "D2": ("D2", "dist2", "distCoeffs2", "dist_coeffs2", "distortion2", "D_2"),
    "R": ("R", "rotation", "R12"),
    "T": ("T", "translation", "T12"),
}
_SIZE_KEYS = ("image_size", "imageSize", "size", "img_size", "resolution")


def _find(data: Mapping[str, Any], canonical: str, source: str) -> Any:
    for key in _ALIASES[canonical]:
        if key in data:
            return data[key]
    raise CalibrationError(
        f"OpenCV stereo calibration {source}: missing field '{canonical}' "
        f"(looked for {', '.join(_ALIASES[canonical])}); it has {sorted(data)}"
    )


def _opencv_size(data: Mapping[str, Any], index: int, source: str) -> tuple[int, int]:
    for key in (
        f"image_size{index}",
        f"imageSize{index}",
        f"size{index}",
        f"resolution{index}",
        *_SIZE_KEYS,
    ):
        if key in data:
            return _resolution(data[key], key, source)
    for wk, hk in (
        (f"width{index}", f"height{index}"),
        ("image_width", "image_height"),
        ("width", "height"),
    ):
        if wk in data and hk in data:
            return _resolution([_scalar(data[wk]), _scalar(data[hk])], f"{wk}/{hk}", source)
    raise CalibrationError(
        f"OpenCV stereo calibration {source}: resolution missing for camera {index}; add "
        "'image_size: [width, height]' (or image_size1 and image_size2 when they differ)"
    )


def _opencv_model(data: Mapping[str, Any], index: int) -> str:
    for key in (f"distortion_model{index}", "distortion_model"):
        if key in data:
            return str(data[key]).strip()
    if "fisheye" in data and bool(_scalar(data["fisheye"])):
        return "equidistant"
    return "radtan"


def _scalar(value: Any) -> Any:
    array = np.asarray(value)
    return array.reshape(-1)[0].item() if array.size == 1 else value


def _opencv_from_dict(data: Mapping[str, Any], source: str) -> Rig:
    cameras: dict[str, CameraModel] = {}
    for index, name in ((1, "left"), (2, "right")):
        width, height = _opencv_size(data, index, source)
        cameras[name] = CameraModel(
            name=name,
            width=width,
            height=height,
            K=_matrix(_find(data, f"K{index}", source), (3, 3), f"K{index}", source),
            distortion_model=_opencv_model(data, index),
            distortion=_vector(_find(data, f"D{index}", source), None, f"D{index}", source),
            source=source,
        )
    R = _find(data, "R", source)
    R = np.asarray(R, dtype=np.float64)
    if R.size == 3:  # a Rodrigues vector
        import cv2

        R = cv2.Rodrigues(R.reshape(3, 1))[0]
    R = check_rotation(R.reshape(3, 3) if R.size == 9 else R, "R", source)
    T = _vector(_find(data, "T", source), 3, "T", source)
    return Rig(
        cameras,
        {("right", "left"): make_transform(R, T)},
        default_pair=("left", "right"),
        source=source,
    )


def read_opencv(path: PathLike) -> Rig:
    """A :class:`Rig` from an OpenCV stereo calibration (FileStorage YAML/XML, YAML, ``.npz``).

    Raises:
        CalibrationError: a missing field (aliases are listed in the message), a wrong shape,
            or ``R`` that is not a rotation.
    """
    source = str(path)
    return _opencv_from_dict(_load_opencv_mapping(Path(path)), source)


def _load_opencv_mapping(path: Path) -> dict[str, Any]:
    head = _head(path)
    if head.startswith(b"PK"):
        with np.load(path, allow_pickle=False) as archive:
            return {key: archive[key] for key in archive.files}
    if head.lstrip().startswith((b"%YAML", b"<?xml", b"<opencv_storage")):
        return _filestorage_mapping(path)
    data = _load_yaml(path)
    if not isinstance(data, Mapping):
        raise UnknownFormatError(f"{path} is not a calibration mapping")
    return dict(data)


def _filestorage_mapping(path: Path) -> dict[str, Any]:
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    if not fs.isOpened():
        raise FormatError(f"OpenCV could not open {path} as a FileStorage YAML/XML file")
    try:
        out: dict[str, Any] = {}
        root = fs.root()
        for key in root.keys():
            node = fs.getNode(key)
            if node.isString():
                out[key] = node.string()
            elif node.isInt() or node.isReal():
                out[key] = node.real()
            elif node.isSeq():
                out[key] = [node.at(i).real() for i in range(node.size())]
            elif node.isMap():
                mat = node.mat()
                if mat is not None:
                    out[key] = np.asarray(mat)
        return out
    finally:
        fs.release()


# --- dispatch ----------------------------------------------------------------------------------


def _head(path: Path) -> bytes:
    if not path.is_file():
        raise FormatError(f"calibration file {path} does not exist")
    with open(path, "rb") as handle:
        return handle.read(256)


def _load_yaml(path: PathLike) -> Any:
    head = _head(Path(path))
    if head.lstrip().startswith(b"%YAML:"):
        raise UnknownFormatError(f"{path} is an OpenCV FileStorage file; read it with read_opencv")
    try:
        with open(path, encoding="utf-8") as handle:
            data = yaml.safe_load(handle)
    except yaml.YAMLError as exc:
        raise FormatError(f"{path} is not valid YAML: {exc}") from exc
    if not isinstance(data, Mapping):
        raise CalibrationError(f"{path} must hold a YAML mapping, got {type(data).__name__}")
    return data


def _matrix(value: Any, shape: tuple[int, int], what: str, source: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(
            f"{what} in {source} must be a {shape[0]}x{shape[1]} matrix of numbers"
        ) from exc
    if array.size == shape[0] * shape[1] and array.ndim == 1:
        array = array.reshape(shape)
    if array.shape != shape:
        raise CalibrationError(
            f"{what} in {source} must be {shape[0]}x{shape[1]}, got shape {array.shape}"
        )
    return array


def detect_format(path: PathLike) -> str:
    """``"dsec"``, ``"kalibr"`` or ``"opencv"`` from the file's content.

    Raises:
        FormatError: the file is missing.
        UnknownFormatError: none of the three layouts matches.
    """
    path = Path(path)
    head = _head(path)
    if head.startswith(b"PK") or head.lstrip().startswith((b"%YAML", b"<?xml", b"<opencv_storage")):
        return "opencv"
    data = _load_yaml(path)
    return _detect_mapping(data, str(path))


def _detect_mapping(data: Mapping[str, Any], source: str) -> str:
    if "intrinsics" in data and "extrinsics" in data:
        return "dsec"
    if any(re.fullmatch(r"cam\d+", str(k)) and isinstance(v, Mapping) for k, v in data.items()):
        return "kalibr"
    if any(k in data for k in _ALIASES["K1"]):
        return "opencv"
    raise UnknownFormatError(
        f"{source} is neither a DSEC cam_to_cam.yaml (intrinsics/extrinsics), a Kalibr camchain "
        f"(cam0, cam1, ...) nor an OpenCV stereo calibration (K1, D1, K2, D2, R, T); its top-level "
        f"keys are {sorted(map(str, data))[:12]}"
    )


_READERS: dict[str, Callable[[PathLike], Rig]] = {
    "dsec": read_dsec,
    "kalibr": read_kalibr,
    "opencv": read_opencv,
}


def read_rig(path: PathLike, format: str | None = None) -> Rig:
    """A :class:`Rig` from any supported calibration file, the format found from its content.

    Args:
        path: the calibration file.
        format: ``"dsec"``, ``"kalibr"`` or ``"opencv"`` to skip detection.

    Raises:
        FormatError: the file is missing or not parseable.
        UnknownFormatError: the layout matches no supported format.
        CalibrationError: a field is missing or inconsistent (named in the message).
    """
    if format is None:
        format = detect_format(path)
    if format not in _READERS:
        raise ValueError(f"unknown calibration format {format!r}; known: {sorted(_READERS)}")
    return _READERS[format](path)
