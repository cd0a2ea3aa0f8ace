"""Stereo pairs with natural statistics, drawn on the fly: a dead-leaves scene of textured
surfaces, each with a smooth disparity field, seen by two cameras with independent responses.

Why: the event-simulated scene families (:mod:`evstereo.sim.scene`) hold a few planar layers
with busy textures. Real scenes have many occluding surfaces of all sizes (the dead-leaves
model's scale-invariant occlusions), large weakly textured regions, thin structures, slanted
and curved surfaces, and two cameras that never agree on brightness. A net pre-trained on the
former learns cues the latter lack. This generator draws the latter from a seed, fast enough
to give every training step new pairs.

Geometry. Rectified rig, ``x_r = x_l - d``. Each surface ``k`` has a disparity field
``d_k(x, y) = a + b·(x - cx) + c·(y - cy) + q·((x - cx)² + (y - cy)²)/W`` in *left-view*
coordinates and a texture and a mask painted in the same coordinates. The left view samples
each surface at ``(x, y)``; the right view at the ``x_l`` whose ``x_l - d_k(x_l, y) = x_r``,
found per row by inverting the monotonic map (``∂d/∂x < 1`` by construction). Surfaces are
drawn far to near by their mean disparity (the painter's order, the same in both views), so
both ground-truth maps are exact and mutually consistent: occlusions, including the strips
one camera alone sees, come out of the drawing.

Photometry. Textures are linear radiance (procedural patterns, ``skimage`` photographs, flat
regions with a gentle gradient, fine 1/f noise), shaded by a smooth illumination field. Each
camera then applies its own gain, gamma, blur and noise (asymmetric augmentation), so the net
cannot match raw brightness.

:func:`draw_natural_pair` draws one pair from a generator; :class:`NaturalPairs` is the
indexable source the trainer reads (``data.generator: natural``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from evstereo.events.container import Events
from evstereo.sim.moving_image import MOTIONS, events_of_moving_image, trajectory
from evstereo.sim.textures import TexturePool, fbm_noise, luminance, texture_square

TEXTURE_KINDS: tuple[str, ...] = ("procedural", "photo", "flat", "fine")
"""The texture families of a surface."""


@dataclass(frozen=True)
class NaturalPairConfig:
    """The distribution pairs are drawn from (pixels, at the pair's own size).

    Attributes:
        height, width: the pair's size in pixels.
        max_disp_px: upper end of the disparity range drawn (nearest surface at most this).
        surfaces: ``(low, high)`` count of surfaces in front of the background.
        radius_fraction: ``(low, high)`` surface radius as a fraction of the width, drawn
            log-uniformly (scale invariance: as many surfaces per octave of size).
        thin_probability: chance that a surface is a thin bar or branch (1-6 px wide).
        texture_weights: chances of :data:`TEXTURE_KINDS`.
        max_slope: bound on ``|∂d/∂x|`` and ``|∂d/∂y|`` of a surface (slant).
        curved_probability: chance that a surface bends (a quadratic term).
        photometric: draw independent gain, gamma, blur and noise for the two views.
    """

    height: int = 96
    width: int = 128
    max_disp_px: float = 44.0
    surfaces: tuple[int, int] = (6, 24)
    radius_fraction: tuple[float, float] = (0.04, 0.6)
    thin_probability: float = 0.12
    texture_weights: tuple[float, float, float, float] = (0.35, 0.35, 0.2, 0.1)
    max_slope: float = 0.25
    curved_probability: float = 0.3
    photometric: bool = True

    def __post_init__(self) -> None:
        if self.height < 8 or self.width < 8:
            raise ValueError(f"a pair must be at least 8x8 (HxW), got {self.height}x{self.width}")
        if not 1 <= self.max_disp_px < self.width:
            raise ValueError(f"max_disp_px must be in [1, width), got {self.max_disp_px}")
        if not 0 <= self.max_slope <= 0.4:
            raise ValueError(f"max_slope must be in [0, 0.4], got {self.max_slope}")
        if len(self.texture_weights) != len(TEXTURE_KINDS) or min(self.texture_weights) < 0:
            raise ValueError(f"texture_weights needs {len(TEXTURE_KINDS)} non-negative weights")


@dataclass(frozen=True)
class NaturalPair:
    """One drawn pair.

    Attributes:
        left: ``(H, W, 3)`` float32 in [0, 1], the left camera's encoded RGB.
        right: ``(H, W)`` float32 in [0, 1], the right camera's encoded gray.
        disparity_left: ``(H, W)`` float32, pixels, ``x_r = x_l - d`` (every pixel valid).
        disparity_right: ``(H, W)`` float32, pixels, on the right grid.
        right_scene: ``(H, W)`` the right view before the camera's pixel noise: what an
            event camera at the right sees (its simulator adds its own noise; a frame's
            noise moving with the image would fire events everywhere).
    """

    left: np.ndarray
    right: np.ndarray
    disparity_left: np.ndarray
    disparity_right: np.ndarray
    right_scene: np.ndarray


def draw_natural_pair(
    rng: np.random.Generator, config: NaturalPairConfig, pool: TexturePool | None = None
) -> NaturalPair:
    """Draw one pair of ``config``'s distribution; the same generator state (and pool) gives
    the same pair.

    Args:
        rng: the generator every random choice comes from.
        config: the distribution.
        pool: textures to reuse (fast); ``None`` makes every texture afresh.

    Examples:
        >>> pair = draw_natural_pair(np.random.default_rng(0), NaturalPairConfig())
        >>> pair.left.shape, pair.right.shape, bool(pair.disparity_left.max() <= 44)
        ((96, 128, 3), (96, 128), True)
    """
    H, W = config.height, config.width
    scene_max = rng.uniform(0.3, 1.0) * config.max_disp_px
    background_disp = rng.uniform(0.0, 0.35) * scene_max
    # the canvas in left coordinates reaches x_l = x_r + d, up to W + max_disp
    canvas_w = W + int(np.ceil(config.max_disp_px)) + 2
    surfaces = [_background(rng, config, H, canvas_w, background_disp, pool)]
    n = int(rng.integers(config.surfaces[0], config.surfaces[1] + 1))
    # inverse depth uniform between the background and the scene's nearest surface
    disps = np.sort(rng.uniform(background_disp, scene_max, n))
    for d in disps:
        surfaces.append(_surface(rng, config, H, canvas_w, float(d), pool))

    shading = _shading(rng, H, canvas_w)
    left_rad = np.zeros((H, W, 3), np.float32)
    right_rad = np.zeros((H, W, 3), np.float32)
    disp_left = np.zeros((H, W), np.float32)
    disp_right = np.zeros((H, W), np.float32)
    xs = np.arange(W, dtype=np.float32)
    ys = np.arange(H, dtype=np.float32)
    grid_x, grid_y = np.meshgrid(xs, ys)
    canvas_x = np.arange(canvas_w, dtype=np.float32)
    for texture, mask, field in surfaces:
        lit = texture * shading[..., None]
        _paint(left_rad, disp_left, lit, mask, field, grid_x, grid_y)
        right_x = _right_to_left_x(field, canvas_x, xs)  # (H, W): x_l of each right pixel
        _paint(right_rad, disp_right, lit, mask, field, right_x, grid_y)
    left, right, right_scene = _cameras(rng, left_rad, right_rad, config.photometric)
    return NaturalPair(left, right, disp_left, disp_right, right_scene)


class NaturalPairs:
    """An indexable source of natural pairs for training and validation.

    Item ``i`` (or ``(i, seed_tuple)``, as :class:`~evstereo.train.data.StepSampler` gives)
    is drawn from ``default_rng([seed, *seed_tuple])`` (or ``[seed, i]``), so a run's batches
    are a function of the step alone and a validation set of ``length`` items is fixed.

    Args:
        config: the pair distribution.
        length: the nominal length (the sampler's epoch); items never repeat across epochs
            when addressed with seed tuples.
        seed: the source's seed (different seeds give disjoint splits in practice).
    """

    def __init__(self, config: NaturalPairConfig, *, length: int = 10_000, seed: int = 0):
        if length < 1:
            raise ValueError(f"length must be >= 1, got {length}")
        self.config, self.length, self.seed = config, int(length), int(seed)
        self._pool: TexturePool | None = None

    def __len__(self) -> int:
        return self.length

    def pair(self, item: int | tuple[int, tuple[int, ...]]) -> NaturalPair:
        """The pair of ``item``."""
        if isinstance(item, tuple):
            index, seeds = item
            key = [self.seed, int(index), *[int(s) for s in seeds]]
        else:
            key = [self.seed, int(item)]
        if self._pool is None:  # made on first use, in the process that draws
            self._pool = TexturePool(self.seed)
        return draw_natural_pair(np.random.default_rng(key), self.config, self._pool)


EVENT_PRESETS: tuple[str, ...] = ("clean", "noisy")
"""The simulator presets :func:`draw_right_events` draws from."""


def draw_right_events(
    right: np.ndarray, rng: np.random.Generator, *, duration_ms: float
) -> tuple[Events, int]:
    """The right camera's events while its (still) image moves along a random motion that
    ends at its pose, so the last window matches the pair's geometry
    (:func:`~evstereo.sim.moving_image.events_of_moving_image`).

    The motion is one of :data:`~evstereo.sim.moving_image.MOTIONS` at a speed of 0.15-0.9
    image widths per second, the sensor one of :data:`EVENT_PRESETS`: the right input then
    does not encode one simulator setting.

    Args:
        right: ``(H, W)`` the right image, encoded gray in [0, 1].
        rng: the generator of the motion, speed, preset and simulator seed.
        duration_ms: the trajectory's length (the windows the net reads, and a lead-in).

    Returns:
        ``(events, t_end_us)``: the events and the exclusive end of their last window.
    """
    H, W = right.shape
    motion = MOTIONS[int(rng.integers(0, len(MOTIONS)))]
    speed = float(np.exp(rng.uniform(np.log(0.15), np.log(0.9))))
    preset = EVENT_PRESETS[int(rng.integers(0, len(EVENT_PRESETS)))]
    seed = int(rng.integers(0, 2**31))
    path = trajectory(motion, H, W, duration_ms=duration_ms, speed=speed, seed=seed)
    events = events_of_moving_image(right, path, preset=preset, seed=seed)
    return events, int(path.t_us[-1]) + 1


def _background(rng, config, H, canvas_w, disp, pool):
    texture = _texture(rng, config, H, canvas_w, allow_flat=False, pool=pool)
    mask = np.ones((H, canvas_w), np.float32)
    return texture, mask, _field(rng, config, H, canvas_w, disp, slope_scale=0.4)


def _surface(rng, config, H, canvas_w, disp, pool):
    W = config.width
    low, high = config.radius_fraction
    radius = W * np.exp(rng.uniform(np.log(low), np.log(high)))
    cx = rng.uniform(-0.1, 1.1) * W + disp  # left coordinates, so the right view sees it too
    cy = rng.uniform(-0.1, 1.1) * H
    if rng.random() < config.thin_probability:
        mask = _thin_mask(rng, H, canvas_w, cx, cy, radius * 2.5)
    else:
        mask = _blob_mask(rng, H, canvas_w, cx, cy, radius)
    texture = _texture(rng, config, H, canvas_w, allow_flat=True, pool=pool)
    return texture, mask, _field(rng, config, H, canvas_w, disp, centre=(cx, cy))


def _field(rng, config, H, canvas_w, disp, *, centre=None, slope_scale=1.0):
    """``(H, canvas_w)`` disparity of one surface in left coordinates, ``∂d/∂x < 1``."""
    cx, cy = centre if centre is not None else (canvas_w / 2, H / 2)
    yy, xx = np.mgrid[0:H, 0:canvas_w].astype(np.float32)
    s = config.max_slope * slope_scale
    bx, by = rng.uniform(-s, s, 2) * min(1.0, 0.15 + disp / 10)
    field = disp + bx * (xx - cx) + by * (yy - cy)
    if rng.random() < config.curved_probability:
        q = rng.uniform(-1, 1) * 0.5 * s
        field = field + q * ((xx - cx) ** 2 + (yy - cy) ** 2) / config.width
    # |∂d/∂x| <= max_slope·(1 + canvas_w/W) < 0.9: the row map x -> x - d increases
    return np.clip(field, 0.0, config.max_disp_px).astype(np.float32)


def _right_to_left_x(field: np.ndarray, canvas_x: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """``(H, W)``: for each right pixel ``x_r`` the left coordinate ``x_l`` with
    ``x_l - d(x_l) = x_r`` on its row (``np.interp`` of the increasing row map)."""
    out = np.empty((field.shape[0], xs.size), np.float32)
    for row in range(field.shape[0]):
        out[row] = np.interp(xs, canvas_x - field[row], canvas_x)
    return out


def _paint(canvas, disparity, texture, mask, field, map_x, map_y):
    """Draw one surface over ``canvas`` ``(H, W, 3)`` and ``disparity`` ``(H, W)`` in place,
    sampling it at left coordinates ``(map_x, map_y)``."""
    tex = cv2.remap(texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    alpha = cv2.remap(mask, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    d = cv2.remap(field, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    canvas *= 1.0 - alpha[..., None]
    canvas += alpha[..., None] * tex
    np.copyto(disparity, d, where=alpha > 0.5)


def _blob_mask(rng, H, W, cx, cy, radius):
    """A soft-edged ellipse, polygon or noisy blob of about ``radius`` px, ``(H, W)`` in [0, 1]."""
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    theta = rng.uniform(0, np.pi)
    aspect = np.exp(rng.uniform(-0.7, 0.7))
    u = ((xx - cx) * np.cos(theta) + (yy - cy) * np.sin(theta)) / (radius * aspect)
    v = (-(xx - cx) * np.sin(theta) + (yy - cy) * np.cos(theta)) * aspect / radius
    kind = rng.integers(0, 3)
    if kind == 0:  # ellipse
        level = 1.0 - np.sqrt(u * u + v * v)
    elif kind == 1:  # a rectangle-like superellipse (man-made objects)
        p = rng.uniform(4, 12)
        level = 1.0 - (np.abs(u) ** p + np.abs(v) ** p) ** (1 / p)
    else:  # an irregular blob: an ellipse with a noisy radius
        noise = cv2.resize(
            rng.random((6, 6)).astype(np.float32), (W, H), interpolation=cv2.INTER_CUBIC
        )
        level = 1.0 - np.sqrt(u * u + v * v) + 0.5 * (noise - 0.5)
    edge = max(radius, 1.0)
    return np.clip(0.5 + level * edge, 0.0, 1.0).astype(np.float32)


def _thin_mask(rng, H, W, cx, cy, length):
    """A thin bar or bent branch 1-6 px wide, ``(H, W)`` in [0, 1]."""
    mask = np.zeros((H, W), np.float32)
    angle = rng.uniform(0, np.pi)
    bend = rng.uniform(-0.6, 0.6)
    t = np.linspace(-0.5, 0.5, 24)
    points = np.stack(
        [cx + length * t * np.cos(angle + bend * t), cy + length * t * np.sin(angle + bend * t)],
        axis=1,
    )
    width = int(rng.integers(1, 7))
    cv2.polylines(
        mask, [np.round(points * 4).astype(np.int32)], False, 1.0, width * 4, cv2.LINE_AA, shift=2
    )
    return mask


def _texture(rng, config, H, W, *, allow_flat, pool=None):
    weights = np.asarray(config.texture_weights, np.float64)
    if not allow_flat:
        weights = weights * (np.asarray(TEXTURE_KINDS) != "flat")
    kind = TEXTURE_KINDS[int(rng.choice(len(TEXTURE_KINDS), p=weights / weights.sum()))]
    if kind == "flat":
        colour = rng.uniform(0.02, 0.8, 3).astype(np.float32)
        ramp = 1.0 + 0.25 * (fbm_noise(rng, 32, octaves=2) - 0.5)
        square = (ramp[..., None] * colour).astype(np.float32)
    elif pool is not None:
        square = pool.draw(rng, kind)
    else:
        square = texture_square(rng, kind)
    # texels of 0.5-2 px, mirrored out to the surface's canvas
    scale = rng.uniform(0.5, 2.0)
    tex = cv2.resize(square, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
    pad = ((0, max(0, H - tex.shape[0] + 1)), (0, max(0, W - tex.shape[1] + 1)), (0, 0))
    tex = np.pad(tex, pad, mode="symmetric")
    y0 = int(rng.integers(0, tex.shape[0] - H + 1))
    x0 = int(rng.integers(0, tex.shape[1] - W + 1))
    return np.ascontiguousarray(np.clip(tex[y0 : y0 + H, x0 : x0 + W], 0.0, 1.0), np.float32)


def _shading(rng, H, W):
    """A smooth illumination field ``(H, W)`` around 1 (light falloff and soft shadows)."""
    field = fbm_noise(rng, 16, octaves=2)
    field = cv2.resize(field, (W, H), interpolation=cv2.INTER_CUBIC)
    return (1.0 + rng.uniform(0.0, 0.6) * (field - 0.5)).astype(np.float32)


def _cameras(rng, left_rad, right_rad, photometric):
    """Encode both views: gain, gamma, blur and noise drawn per camera."""
    exposure = rng.uniform(0.6, 1.6)
    left, _ = _encode(rng, left_rad * exposure, photometric)
    right_rgb, right_scene_rgb = _encode(rng, right_rad * exposure, photometric)
    right = np.clip(luminance(right_rgb), 0.0, 1.0).astype(np.float32)
    return left, right, np.clip(luminance(right_scene_rgb), 0.0, 1.0).astype(np.float32)


def _encode(rng, radiance, photometric):
    """``(image, image before the pixel noise)``, both ``(H, W, 3)`` float32 in [0, 1]."""
    if not photometric:
        image = (np.clip(radiance, 0.0, 1.0) ** (1 / 2.2)).astype(np.float32)
        return image, image
    gain = rng.uniform(0.7, 1.4)
    gamma = rng.uniform(1.6, 2.6)
    image = np.clip(radiance * gain, 0.0, 1.0) ** (1 / gamma)
    image = image * rng.uniform(0.9, 1.1, 3).astype(np.float32)  # white balance
    sigma = rng.uniform(0.0, 0.9)
    if sigma > 0.3:
        image = cv2.GaussianBlur(image, (0, 0), sigma)
    noise = rng.uniform(0.0, 0.02)
    noisy = image + rng.normal(0.0, noise, image.shape).astype(np.float32)
    return np.clip(noisy, 0.0, 1.0).astype(np.float32), np.clip(image, 0.0, 1.0).astype(np.float32)
