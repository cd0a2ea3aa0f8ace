"""Calibration model and readers: DSEC (real file), Kalibr, OpenCV FileStorage/YAML/npz."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from evstereo.errors import CalibrationError, FormatError, UnknownFormatError
from evstereo.rig import CameraModel, Rig, read_rig
from evstereo.rig.calibration import invert_transform, make_transform
from evstereo.rig.readers import detect_format

K1 = np.array([[400.0, 0, 160], [0, 401.0, 120], [0, 0, 1]])
K2 = np.array([[250.0, 0, 120], [0, 250.0, 90], [0, 0, 1]])
D1 = np.array([-0.2, 0.05, 0.001, -0.002, 0.0])
D2 = np.array([-0.1, 0.02, 0.0, 0.001])
R = cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))[0]
T = np.array([-0.1, 0.002, 0.003])


def test_dsec_file_gives_cam1_cam3_pair(shared_data):
    rig = read_rig(shared_data / "calibration" / "dsec_cam_to_cam.yaml")
    assert sorted(rig.cameras) == ["cam0", "cam1", "cam2", "cam3"]
    assert rig.default_pair == ("cam1", "cam3")
    cam1, cam3 = rig.camera("cam1"), rig.camera("cam3")
    assert (cam1.width, cam1.height, cam3.width, cam3.height) == (1440, 1080, 640, 480)
    assert cam1.K[0, 0] == pytest.approx(1188.2465678958474)
    assert cam3.distortion_model == "radtan" and cam3.distortion.shape == (4,)
    pair = rig.pair()
    # cam3 <- cam1 = T_32 @ T_21 (DSEC: about 0.55 m to the right)
    assert pair.baseline == pytest.approx(0.5554, abs=1e-3)
    assert pair.T[0] < 0
    # cam0 <-> cam3: the event pair, whose rectified Q has 1/B = 1.6688
    assert 1 / np.linalg.norm(rig.transform("cam3", "cam0")[:3, 3]) == pytest.approx(
        1.6688, abs=1e-3
    )


def _kalibr_dict(model="radtan", coeffs=(-0.2, 0.05, 0.001, -0.002)):
    return {
        "cam0": {
            "camera_model": "pinhole",
            "intrinsics": [400.0, 401.0, 160.0, 120.0],
            "distortion_model": model,
            "distortion_coeffs": list(coeffs),
            "resolution": [320, 240],
        },
        "cam1": {
            "camera_model": "pinhole",
            "intrinsics": [250.0, 250.0, 120.0, 90.0],
            "distortion_model": "equidistant",
            "distortion_coeffs": [0.01, -0.002, 0.0, 0.0],
            "resolution": [240, 180],
            "T_cn_cnm1": make_transform(R, T).tolist(),
        },
    }


def test_kalibr_camchain(tmp_path):
    path = tmp_path / "camchain.yaml"
    path.write_text(yaml.safe_dump(_kalibr_dict()))
    assert detect_format(path) == "kalibr"
    rig = read_rig(path)
    pair = rig.pair()
    assert pair.left.name == "cam0" and pair.right.is_fisheye
    np.testing.assert_allclose(pair.R, R, atol=1e-12)
    np.testing.assert_allclose(pair.T, T, atol=1e-12)
    np.testing.assert_allclose(pair.left.K, K1)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["cam1"].pop("resolution"), "missing field 'resolution'"),
        (lambda d: d["cam0"].update(distortion_coeffs=[0.1, 0.2, 0.3]), "must number 4 or 5"),
        (lambda d: d["cam0"].update(intrinsics=[1.0, 2.0]), "must hold 4 numbers"),
        (lambda d: d["cam0"].update(camera_model="omni"), "must be 'pinhole'"),
        (lambda d: d["cam1"].update(T_cn_cnm1=np.diag([2.0, 1, 1, 1]).tolist()), "not a rotation"),
    ],
)
def test_kalibr_errors_name_field_and_file(tmp_path, change, message):
    data = _kalibr_dict()
    change(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(CalibrationError, match=message) as info:
        read_rig(path)
    assert str(path) in str(info.value)


def _write_filestorage(path, names=("K1", "D1", "K2", "D2", "R", "T"), size=True):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for name, value in zip(names, (K1, D1, K2, D2, R, T), strict=True):
        fs.write(
            name, np.asarray(value, dtype=np.float64).reshape(-1, 1) if value.ndim == 1 else value
        )
    if size:
        fs.write("image_size1", np.array([[320], [240]], dtype=np.float64))
        fs.write("image_size2", np.array([[240], [180]], dtype=np.float64))
    fs.release()


@pytest.mark.parametrize("suffix", [".yaml", ".xml"])
@pytest.mark.parametrize(
    "names",
    [("K1", "D1", "K2", "D2", "R", "T"), ("M1", "dist1", "cameraMatrix2", "distCoeffs2", "R", "T")],
)
def test_opencv_filestorage(tmp_path, suffix, names):
    path = tmp_path / f"stereo{suffix}"
    _write_filestorage(path, names)
    assert detect_format(path) == "opencv"
    pair = read_rig(path).pair()
    np.testing.assert_allclose(pair.left.K, K1)
    np.testing.assert_allclose(pair.right.distortion, D2)
    np.testing.assert_allclose(pair.R, R, atol=1e-12)
    assert (pair.left.width, pair.right.height) == (320, 180)


def test_opencv_npz_and_plain_yaml(tmp_path):
    npz = tmp_path / "stereo.npz"
    np.savez(npz, K1=K1, D1=D1, K2=K2, D2=D2, R=R, T=T, image_size=np.array([320, 240]))
    pair = read_rig(npz).pair("left", "right")
    np.testing.assert_allclose(pair.T, T)
    assert pair.right.width == 320
    plain = tmp_path / "stereo.yml"
    plain.write_text(
        yaml.safe_dump(
            {
                "K1": K1.tolist(),
                "D1": D1.tolist(),
                "K2": K2.tolist(),
                "D2": D2.tolist(),
                "R": R.tolist(),
                "T": T.tolist(),
                "image_size": [320, 240],
                "distortion_model": "plumb_bob",
            }
        )
    )
    assert read_rig(plain).camera("left").distortion_model == "radtan"


def test_opencv_missing_size_and_bad_rotation(tmp_path):
    path = tmp_path / "nosize.yaml"
    _write_filestorage(path, size=False)
    with pytest.raises(CalibrationError, match="resolution missing") as info:
        read_rig(path)
    assert str(path) in str(info.value)
    npz = tmp_path / "badR.npz"
    np.savez(npz, K1=K1, D1=D1, K2=K2, D2=D2, R=R * 1.1, T=T, image_size=[320, 240])
    with pytest.raises(CalibrationError, match="R in .* is not a rotation"):
        read_rig(npz)
    np.savez(npz, K1=K1[:2], D1=D1, K2=K2, D2=D2, R=R, T=T, image_size=[320, 240])
    with pytest.raises(CalibrationError, match="K1 in .* must be 3x3"):
        read_rig(npz)
    np.savez(npz, D1=D1, K2=K2, D2=D2, R=R, T=T, image_size=[320, 240])
    with pytest.raises(CalibrationError, match="missing field 'K1'"):
        read_rig(npz)


def test_unknown_and_missing_files(tmp_path):
    path = tmp_path / "other.yaml"
    path.write_text("foo: 1\nbar: [1, 2]\n")
    with pytest.raises(UnknownFormatError, match="neither a DSEC"):
        read_rig(path)
    with pytest.raises(FormatError, match="does not exist"):
        read_rig(tmp_path / "absent.yaml")


def test_camera_model_validation():
    with pytest.raises(CalibrationError, match="K of camera 'c' must be 3x3"):
        CameraModel("c", 10, 10, np.eye(2))
    with pytest.raises(CalibrationError, match="resolution of camera 'c' must be positive"):
        CameraModel("c", 0, 10, K1)
    with pytest.raises(CalibrationError, match="distortion model"):
        CameraModel("c", 10, 10, K1, "division")
    with pytest.raises(CalibrationError, match=r"\(equidistant\) must number 4, got 5"):
        CameraModel("c", 10, 10, K1, "fisheye", np.zeros(5))
    assert CameraModel("c", 10, 10, K1, "fisheye", np.zeros(4)).distortion_model == "equidistant"


def test_rig_errors():
    cam = CameraModel("a", 10, 10, K1)
    with pytest.raises(CalibrationError, match="names camera 'z'"):
        Rig({"a": cam}, {("z", "a"): np.eye(4)})
    rig = Rig({"a": cam, "b": CameraModel("b", 10, 10, K1)}, {})
    with pytest.raises(CalibrationError, match="no chain of extrinsics"):
        rig.transform("a", "b")
    with pytest.raises(CalibrationError, match="no default pair"):
        rig.pair()
    with pytest.raises(CalibrationError, match="no camera 'q'"):
        rig.camera("q")


rotvec = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)
trans = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3)


@settings(max_examples=30, deadline=None)
@given(rotvec, trans, rotvec, trans)
def test_chained_transforms_compose_and_invert(r1, t1, r2, t2):
    cams = {n: CameraModel(n, 10, 10, K1) for n in "abc"}
    T_ba = make_transform(cv2.Rodrigues(np.array(r1))[0], t1)
    T_cb = make_transform(cv2.Rodrigues(np.array(r2))[0], t2)
    rig = Rig(cams, {("b", "a"): T_ba, ("c", "b"): T_cb})
    np.testing.assert_allclose(rig.transform("c", "a"), T_cb @ T_ba, atol=1e-9)
    np.testing.assert_allclose(rig.transform("a", "c"), invert_transform(T_cb @ T_ba), atol=1e-9)
    np.testing.assert_allclose(rig.transform("a", "a"), np.eye(4), atol=1e-12)
