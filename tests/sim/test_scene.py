"""Rig presets, scene generation, textures and the two families' statistics."""

from __future__ import annotations

import numpy as np
import pytest

from evstereo.sim.rig import StereoRig
from evstereo.sim.scene import FAMILIES, EgoMotion, Layer, Scene, generate_scene
from evstereo.sim.textures import (
    PHOTO_NAMES,
    PROCEDURAL_KINDS,
    gradient_kurtosis,
    load_photo,
    luminance,
    photo_texture,
    procedural_texture,
)


def test_presets_give_the_documented_disparity_range():
    assert StereoRig.preset("cpu").disparity(0.65) == pytest.approx(28.3, abs=0.1)
    assert StereoRig.preset("davis346").disparity(0.65) == pytest.approx(38.5, abs=0.1)
    sizes = {
        n: (StereoRig.preset(n).height, StereoRig.preset(n).width)
        for n in ("cpu", "davis240", "davis346", "dsec")
    }
    assert sizes == {
        "cpu": (128, 160),
        "davis240": (180, 240),
        "davis346": (260, 346),
        "dsec": (480, 640),
    }
    rig = StereoRig.preset("davis346")
    assert rig.depth(rig.disparity(2.0)) == pytest.approx(2.0)


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown rig preset 'kinect'.*cpu.*davis346"):
        StereoRig.preset("kinect")


def test_resized_rig_keeps_field_of_view():
    rig = StereoRig.preset("cpu")
    small = rig.resized(64, 80)
    assert small.disparity(1.0) == pytest.approx(rig.disparity(1.0) / 2)
    assert small.cx == pytest.approx(39.5) and small.cy == pytest.approx(31.5)


def test_scene_is_deterministic_by_seed():
    rig = StereoRig.preset("cpu")
    for family in FAMILIES:
        a = generate_scene(family, rig, seed=7)
        b = generate_scene(family, rig, seed=7)
        c = generate_scene(family, rig, seed=8)
        assert len(a.layers) == len(b.layers)
        for la, lb in zip(a.layers, b.layers, strict=True):
            assert np.array_equal(la.texture, lb.texture)
            assert np.array_equal(la.origin_m, lb.origin_m)
            assert la.shape == lb.shape
        assert a.ego == b.ego
        assert not np.array_equal(a.layers[0].texture, c.layers[0].texture)


def test_scene_structure():
    rig = StereoRig.preset("cpu")
    for seed in range(4):
        scene = generate_scene("pretrain", rig, seed)
        assert scene.layers[0].shape == "full"
        assert 3 <= len(scene.layers) - 1 <= 7
        depths = [layer.origin_m[2] for layer in scene.layers[1:]]
        assert all(0.7 <= d <= 4.0 for d in depths)
        assert scene.layers[0].origin_m[2] > max(depths)
        for layer in scene.layers:
            assert layer.texture.dtype == np.float32
            assert 0.0 <= layer.texture.min() and layer.texture.max() <= 1.0
            assert abs(layer.u_axis @ layer.v_axis) < 1e-9


def test_unknown_family():
    with pytest.raises(ValueError, match="unknown scene family 'indoor'"):
        generate_scene("indoor", StereoRig.preset("cpu"), 0)


def test_families_differ_in_statistics():
    """Photo textures have heavy-tailed gradients, the procedural ones do not; the target
    family's background is nearer (larger disparity)."""
    rig = StereoRig.preset("cpu")
    kurt = {}
    background = {}
    for family in FAMILIES:
        scenes = [generate_scene(family, rig, s) for s in range(6)]
        kurt[family] = np.median(
            [
                np.median([gradient_kurtosis(luminance(lay.texture)) for lay in sc.layers])
                for sc in scenes
            ]
        )
        background[family] = [rig.disparity(sc.layers[0].origin_m[2]) for sc in scenes]
    assert kurt["pretrain"] < 3.0 < 5.0 < kurt["target"]
    assert max(background["pretrain"]) < min(background["target"])


def test_layer_shapes_contain():
    tex = np.zeros((8, 8, 3), np.float32)
    rect = Layer(tex, 0.1, shape="rect", half_extent_m=(1.0, 0.5))
    ellipse = Layer(tex, 0.1, shape="ellipse", half_extent_m=(1.0, 0.5))
    triangle = Layer(tex, 0.1, shape="polygon", polygon_m=np.array([[0, 0], [1, 0], [0, 1.0]]))
    u = np.array([0.0, 0.9, 0.9, 0.2, 0.6])
    v = np.array([0.0, 0.4, 0.6, 0.2, 0.6])
    assert rect.contains(u, v).tolist() == [True, True, False, True, False]
    assert ellipse.contains(u, v).tolist() == [True, False, False, True, False]
    assert triangle.contains(u + 1e-3, v + 1e-3).tolist() == [True, False, False, True, False]
    with pytest.raises(ValueError, match="unknown layer shape"):
        Layer(tex, 0.1, shape="star")
    with pytest.raises(ValueError, match=r"texture must be \(S, S, 3\)"):
        Layer(np.zeros((8, 8)), 0.1)


def test_ego_motion_pose():
    ego = EgoMotion(velocity_m_s=(1.0, 0.0, 0.0), angular_velocity_rad_s=(0.0, 0.2, 0.0))
    rotation, centre = ego.pose(0.5)
    assert np.allclose(centre, [0.5, 0.0, 0.0])
    assert np.allclose(rotation @ rotation.T, np.eye(3))
    assert np.arccos((np.trace(rotation) - 1) / 2) == pytest.approx(0.1)
    scene = Scene(layers=(Layer(np.zeros((4, 4, 3), np.float32), 0.1),), ego=EgoMotion((1, 0, 0)))
    origins, _, _ = scene.posed_layers(0.5, camera_x_m=0.2)
    assert np.allclose(origins[0], [-0.7, 0.0, 10.0])


def test_textures_ranges_and_kinds(rng):
    for kind in PROCEDURAL_KINDS:
        tex = procedural_texture(rng, 32, kind)
        assert tex.shape == (32, 32, 3) and tex.dtype == np.float32
        assert 0.0 <= tex.min() and tex.max() <= 1.0 and tex.std() > 0.02
    with pytest.raises(ValueError, match="unknown texture kind"):
        procedural_texture(rng, 32, "plaid")
    photo = photo_texture(rng, 48)
    assert photo.shape == (48, 48, 3) and 0.0 <= photo.min() and photo.max() <= 1.0


@pytest.mark.parametrize("name", PHOTO_NAMES)
def test_photos_ship_with_scikit_image(name):
    photo = load_photo(name)
    assert photo.ndim == 3 and photo.shape[2] == 3 and photo.dtype == np.float32
    assert 0.0 <= photo.min() and photo.max() <= 1.0


def test_unknown_photo():
    with pytest.raises(ValueError, match="unknown photo 'eagle'"):
        load_photo("eagle")
