"""Synthetic scenes: textured planar layers at different depths, moving over time.

A scene is a far background plane plus a few objects. Every layer is a plane in 3-D with a
texture in its own plane coordinates ``(u, v)`` (metres, origin at the layer's centre, axes
``u_axis`` and ``v_axis``); an object is the part of its plane inside a rectangle, an ellipse
or a polygon in those coordinates. Fronto-parallel layers have ``u_axis = X``, ``v_axis = Y``;
slanted ones are turned about the vertical and horizontal axes, so their depth varies linearly
across the image (a plane ``Z(x, y)`` in camera coordinates).

Motion: each layer translates at a constant velocity (``velocity_m_s``, its Z component a
slow change of depth and thus of apparent size), and the rig moves with a constant linear
and angular velocity (ego-motion). World coordinates are those of the left camera at t = 0.

Two families with different statistics give a domain gap (:data:`FAMILIES`):

* ``pretrain``: 3-7 random objects (rectangles, ellipses, polygons), procedural textures,
  a far fronto-parallel background, random ego- and object motion in all directions.
* ``target``: 2-4 larger, mostly rectangular and often slanted objects with photographs
  from ``skimage.data``, a nearer slanted background wall, sideways ego-motion (a camera
  panning past the scene) and slower objects.

:func:`generate_scene` draws a scene from a seed; the same seed gives the same scene.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from evstereo.sim.rig import StereoRig
from evstereo.sim.textures import photo_texture, procedural_texture

SHAPES: tuple[str, ...] = ("full", "rect", "ellipse", "polygon")


@dataclass(frozen=True, eq=False)
class Layer:
    """One textured plane.

    Args:
        texture: ``(S, S, 3)`` float32 linear radiance in [0, 1]; texel ``(i, j)`` is at plane
            coordinates ``u = (j - S/2 + offset[0])·texel_m``, ``v = (i - S/2 + offset[1])·texel_m``.
        texel_m: size of one texel on the plane, metres.
        shape: ``"full"`` (unbounded, the background), ``"rect"``, ``"ellipse"`` or ``"polygon"``.
        half_extent_m: ``(a, b)`` half width and height of the rectangle / ellipse, metres.
        polygon_m: ``(K, 2)`` polygon vertices in plane coordinates (shape ``"polygon"``).
        origin_m: ``(3,)`` plane centre at t = 0, world coordinates, metres.
        u_axis: ``(3,)`` unit vector of the texture's u direction, world.
        v_axis: ``(3,)`` unit vector of the texture's v direction, orthogonal to ``u_axis``.
        velocity_m_s: ``(3,)`` constant velocity of the layer, metres per second.
        texture_offset: ``(2,)`` texel offset of the texture (shifts the pattern).
    """

    texture: np.ndarray
    texel_m: float
    shape: str = "full"
    half_extent_m: tuple[float, float] = (1.0, 1.0)
    polygon_m: np.ndarray | None = None
    origin_m: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 10.0]))
    u_axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    v_axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    velocity_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    texture_offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"unknown layer shape {self.shape!r}; known shapes are {SHAPES}")
        tex = np.asarray(self.texture, np.float32)
        if tex.ndim != 3 or tex.shape[2] != 3:
            raise ValueError(f"texture must be (S, S, 3), got shape {tex.shape}")
        if self.shape == "polygon" and (self.polygon_m is None or len(self.polygon_m) < 3):
            raise ValueError("a polygon layer needs polygon_m with at least 3 vertices")
        object.__setattr__(self, "texture", tex)
        for name in ("origin_m", "u_axis", "v_axis", "velocity_m_s"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), np.float64))

    @property
    def normal(self) -> np.ndarray:
        """``(3,)`` unit normal ``u_axis × v_axis`` (world)."""
        n = np.cross(self.u_axis, self.v_axis)
        return n / np.linalg.norm(n)

    def origin_at(self, t_s: float) -> np.ndarray:
        """``(3,)`` plane centre at time ``t_s`` seconds, world."""
        return self.origin_m + self.velocity_m_s * t_s

    def contains(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Bool array: which plane points ``(u, v)`` (metres, any shape) lie inside the shape."""
        if self.shape == "full":
            return np.ones(np.shape(u), bool)
        a, b = self.half_extent_m
        if self.shape == "rect":
            return (np.abs(u) <= a) & (np.abs(v) <= b)
        if self.shape == "ellipse":
            return (u / a) ** 2 + (v / b) ** 2 <= 1.0
        return _inside_polygon(u, v, np.asarray(self.polygon_m, np.float64))

    def bounding_points(self) -> np.ndarray:
        """``(P, 2)`` plane points spread over the shape (for speed estimates)."""
        a, b = self.half_extent_m
        g = np.linspace(-1.0, 1.0, 5)
        uu, vv = np.meshgrid(g * a, g * b)
        return np.stack([uu.ravel(), vv.ravel()], axis=1)


@dataclass(frozen=True)
class EgoMotion:
    """Constant-velocity motion of the rig (the left camera), world coordinates.

    Args:
        velocity_m_s: ``(3,)`` linear velocity of the left camera centre.
        angular_velocity_rad_s: ``(3,)`` rotation vector rate (camera-to-world), rad/s.
    """

    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_velocity_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def pose(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """``(R, C)``: camera-to-world rotation ``(3, 3)`` and left camera centre ``(3,)``."""
        rotation = _rodrigues(np.asarray(self.angular_velocity_rad_s, np.float64) * t_s)
        return rotation, np.asarray(self.velocity_m_s, np.float64) * t_s


@dataclass(frozen=True, eq=False)
class Scene:
    """Layers (background first) and the rig's motion; see the module docstring."""

    layers: tuple[Layer, ...]
    ego: EgoMotion = EgoMotion()
    family: str = "custom"

    def posed_layers(
        self, t_s: float, camera_x_m: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Layer planes in the coordinates of one camera at time ``t_s``.

        Args:
            t_s: time in seconds.
            camera_x_m: the camera's offset along the rig's X axis (0 left, baseline right).

        Returns:
            ``(origins, u_axes, v_axes)``, each ``(L, 3)`` float64, camera coordinates.
        """
        rotation, centre = self.ego.pose(t_s)
        world_to_cam = rotation.T
        origins = np.stack([layer.origin_at(t_s) for layer in self.layers]) - centre
        origins = origins @ world_to_cam.T
        origins[:, 0] -= camera_x_m
        u_axes = np.stack([layer.u_axis for layer in self.layers]) @ world_to_cam.T
        v_axes = np.stack([layer.v_axis for layer in self.layers]) @ world_to_cam.T
        return origins, u_axes, v_axes


@dataclass(frozen=True)
class SceneFamily:
    """The distribution a family draws scenes from (depths in metres, speeds per second)."""

    objects: tuple[int, int]
    shapes: tuple[str, ...]
    shape_weights: tuple[float, ...]
    size_fraction: tuple[float, float]
    object_depth_m: tuple[float, float]
    background_depth_m: tuple[float, float]
    background_slant_deg: float
    slant_probability: float
    slant_deg: float
    textures: str
    ego_velocity_m_s: tuple[float, float, float]
    ego_lateral_min_m_s: float
    ego_rotation_rad_s: float
    object_speed_m_s: float
    object_depth_speed_m_s: float


FAMILIES: dict[str, SceneFamily] = {
    "pretrain": SceneFamily(
        objects=(3, 7),
        shapes=("rect", "ellipse", "polygon"),
        shape_weights=(1.0, 1.0, 1.0),
        size_fraction=(0.12, 0.4),
        object_depth_m=(0.75, 4.0),
        background_depth_m=(6.0, 12.0),
        background_slant_deg=10.0,
        slant_probability=0.35,
        slant_deg=45.0,
        textures="procedural",
        ego_velocity_m_s=(0.25, 0.2, 0.15),
        ego_lateral_min_m_s=0.0,
        ego_rotation_rad_s=0.25,
        object_speed_m_s=0.3,
        object_depth_speed_m_s=0.1,
    ),
    "target": SceneFamily(
        objects=(2, 4),
        shapes=("rect", "ellipse", "polygon"),
        shape_weights=(3.0, 1.0, 1.0),
        size_fraction=(0.25, 0.55),
        object_depth_m=(0.8, 2.5),
        background_depth_m=(3.0, 6.0),
        background_slant_deg=25.0,
        slant_probability=0.6,
        slant_deg=40.0,
        textures="photo",
        ego_velocity_m_s=(0.4, 0.05, 0.05),
        ego_lateral_min_m_s=0.15,
        ego_rotation_rad_s=0.08,
        object_speed_m_s=0.12,
        object_depth_speed_m_s=0.04,
    ),
}


def generate_scene(
    family: str | SceneFamily, rig: StereoRig, seed: int | np.random.Generator
) -> Scene:
    """Draw a scene of ``family`` for ``rig`` (objects are placed in its field of view).

    Args:
        family: a name in :data:`FAMILIES` or a :class:`SceneFamily`.
        rig: the stereo rig (its field of view sets object positions and sizes).
        seed: an int seed or a generator; the same seed gives the same scene.

    Raises:
        ValueError: an unknown family name.

    Examples:
        >>> scene = generate_scene("pretrain", StereoRig.preset("cpu"), seed=0)
        >>> scene.layers[0].shape, 4 <= len(scene.layers) <= 8
        ('full', True)
    """
    name = family if isinstance(family, str) else "custom"
    if isinstance(family, str):
        if family not in FAMILIES:
            raise ValueError(f"unknown scene family {family!r}; known are {sorted(FAMILIES)}")
        family = FAMILIES[family]
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    f = rig.focal_px

    def texture(size: int) -> np.ndarray:
        if family.textures == "photo":
            return photo_texture(rng, size)
        return procedural_texture(rng, size)

    # Background: a large plane, its texels about 1-2 px in the image.
    z_bg = rng.uniform(*family.background_depth_m)
    slant = np.deg2rad(family.background_slant_deg)
    u_axis, v_axis = _slanted_axes(rng.uniform(-slant, slant), rng.uniform(-slant, slant) / 3)
    background = Layer(
        texture=texture(384),
        texel_m=z_bg / f * rng.uniform(1.0, 2.0),
        shape="full",
        origin_m=np.array([0.0, 0.0, z_bg]),
        u_axis=u_axis,
        v_axis=v_axis,
        velocity_m_s=np.zeros(3),
        texture_offset=tuple(rng.uniform(-50, 50, 2)),
    )

    n_objects = int(rng.integers(family.objects[0], family.objects[1] + 1))
    inv = rng.uniform(1 / family.object_depth_m[1], 1 / family.object_depth_m[0], n_objects)
    depths = np.sort(1.0 / inv)[::-1]  # far to near, so later layers tend to occlude
    weights = np.asarray(family.shape_weights) / np.sum(family.shape_weights)
    objects = []
    for z in depths:
        shape = str(rng.choice(family.shapes, p=weights))
        cx_px = rng.uniform(-0.05, 1.05) * rig.width
        cy_px = rng.uniform(0.0, 1.0) * rig.height
        centre = np.array([(cx_px - rig.cx) * z / f, (cy_px - rig.cy) * z / f, z])
        half = rng.uniform(*family.size_fraction) * rig.width * z / (2 * f)
        aspect = rng.uniform(0.5, 1.6)
        a, b = half * np.sqrt(aspect), half / np.sqrt(aspect)
        polygon = _random_polygon(rng, a, b) if shape == "polygon" else None
        if rng.random() < family.slant_probability:
            limit = np.deg2rad(family.slant_deg)
            # keep the whole object well in front of the camera
            limit = min(limit, np.arcsin(min(1.0, 0.5 * z / max(a, b))))
            u_axis, v_axis = _slanted_axes(rng.uniform(-limit, limit), rng.uniform(-limit, limit))
        else:
            u_axis, v_axis = _slanted_axes(0.0, 0.0)
        speed = family.object_speed_m_s
        velocity = np.array(
            [
                rng.uniform(-speed, speed),
                rng.uniform(-speed, speed) * 0.6,
                rng.uniform(-1, 1) * family.object_depth_speed_m_s,
            ]
        )
        objects.append(
            Layer(
                texture=texture(256),
                texel_m=z / f * rng.uniform(1.0, 2.0),
                shape=shape,
                half_extent_m=(float(a), float(b)),
                polygon_m=polygon,
                origin_m=centre,
                u_axis=u_axis,
                v_axis=v_axis,
                velocity_m_s=velocity,
                texture_offset=tuple(rng.uniform(-30, 30, 2)),
            )
        )

    vx, vy, vz = family.ego_velocity_m_s
    lateral = rng.uniform(family.ego_lateral_min_m_s, vx) * rng.choice([-1.0, 1.0])
    ego = EgoMotion(
        velocity_m_s=(float(lateral), float(rng.uniform(-vy, vy)), float(rng.uniform(-vz, vz))),
        angular_velocity_rad_s=tuple(
            float(w) for w in rng.uniform(-1, 1, 3) * family.ego_rotation_rad_s * (1, 1, 0.3)
        ),
    )
    return Scene(layers=(background, *objects), ego=ego, family=name)


def _slanted_axes(yaw: float, pitch: float) -> tuple[np.ndarray, np.ndarray]:
    """Plane axes turned by ``yaw`` about Y and ``pitch`` about X (radians)."""
    rotation = _rodrigues(np.array([0.0, yaw, 0.0])) @ _rodrigues(np.array([pitch, 0.0, 0.0]))
    return rotation[:, 0].copy(), rotation[:, 1].copy()


def _random_polygon(rng: np.random.Generator, a: float, b: float) -> np.ndarray:
    k = int(rng.integers(3, 8))
    angles = np.sort(rng.uniform(0, 2 * np.pi, k))
    radius = rng.uniform(0.6, 1.0, k)
    return np.stack([a * radius * np.cos(angles), b * radius * np.sin(angles)], axis=1)


def _inside_polygon(u: np.ndarray, v: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule, vectorised over points (one pass per polygon edge)."""
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    inside = np.zeros(u.shape, bool)
    k = len(polygon)
    for i in range(k):
        (u0, v0), (u1, v1) = polygon[i], polygon[(i + 1) % k]
        crosses = (v0 > v) != (v1 > v)
        with np.errstate(divide="ignore", invalid="ignore"):
            u_cross = u0 + (v - v0) * (u1 - u0) / (v1 - v0)
        inside ^= crosses & (u < u_cross)
    return inside


def _rodrigues(rotvec: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rotation matrix of a rotation vector (radians)."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.eye(3)
    kx, ky, kz = rotvec / angle
    k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)
