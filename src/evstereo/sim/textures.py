"""Textures for the synthetic scenes: procedural patterns and photographs shipped with
scikit-image.

Every texture is a ``(S, S, 3)`` float32 array of *linear scene radiance* in ``[0, 1]``: the
cameras apply their own gain and response to it (see :mod:`evstereo.sim.render`). Photographs
are sRGB-encoded, so they are linearised with a 2.2 power before use.

All generators draw their randomness from the passed-in ``np.random.Generator``.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

PROCEDURAL_KINDS: tuple[str, ...] = ("noise", "stripes", "checkers", "blobs")
"""The procedural texture kinds."""

PHOTO_NAMES: tuple[str, ...] = (
    "astronaut",
    "brick",
    "camera",
    "chelsea",
    "coffee",
    "coins",
    "grass",
    "gravel",
    "hubble_deep_field",
    "immunohistochemistry",
    "moon",
    "page",
    "rocket",
    "text",
)
"""Photographs of ``skimage.data`` that are inside the scikit-image wheel (no download)."""


def fbm_noise(rng: np.random.Generator, size: int, octaves: int = 5, persistence: float = 0.55):
    """Multi-octave value noise ("fractal Brownian motion").

    Returns:
        ``(size, size)`` float32 in ``[0, 1]``.
    """
    out = np.zeros((size, size), np.float32)
    amplitude, total = 1.0, 0.0
    cells = int(rng.integers(4, 17))
    for _ in range(octaves):
        grid = rng.random((cells + 1, cells + 1)).astype(np.float32)
        out += amplitude * cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC)
        total += amplitude
        amplitude *= persistence
        cells *= 2
    return _normalise(out / total)


def stripes(rng: np.random.Generator, size: int) -> np.ndarray:
    """Oriented sinusoidal stripes, sharpened, with noise; ``(size, size)`` float32 in [0, 1]."""
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    theta = rng.uniform(0, np.pi)
    period = rng.uniform(4, 16)
    phase = (xx * np.cos(theta) + yy * np.sin(theta)) * (2 * np.pi / period)
    wave = np.tanh(rng.uniform(1, 4) * np.sin(phase))
    return _normalise(wave + 0.5 * (fbm_noise(rng, size, octaves=4) - 0.5))


def checkers(rng: np.random.Generator, size: int) -> np.ndarray:
    """A rotated checkerboard with noise; ``(size, size)`` float32 in [0, 1]."""
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    theta = rng.uniform(0, np.pi / 2)
    square = rng.uniform(4, 14)
    u = (xx * np.cos(theta) + yy * np.sin(theta)) / square
    v = (-xx * np.sin(theta) + yy * np.cos(theta)) / square
    board = ((np.floor(u) + np.floor(v)) % 2).astype(np.float32)
    board = cv2.GaussianBlur(board, (0, 0), 0.6)
    return _normalise(0.8 * board + 0.4 * fbm_noise(rng, size, octaves=4))


def blobs(rng: np.random.Generator, size: int) -> np.ndarray:
    """Soft random blobs of several sizes; ``(size, size)`` float32 in [0, 1]."""
    out = np.zeros((size, size), np.float32)
    for sigma in (1.0, 2.5, 6.0):
        n = int(size * size / (40 * sigma * sigma)) + 1
        seeds = np.zeros((size, size), np.float32)
        seeds[rng.integers(0, size, n), rng.integers(0, size, n)] = rng.choice([-1.0, 1.0], n)
        out += cv2.GaussianBlur(seeds, (0, 0), sigma) * sigma
    return _normalise(np.tanh(3 * out / (np.abs(out).max() + 1e-6)))


_PATTERNS = {"noise": fbm_noise, "stripes": stripes, "checkers": checkers, "blobs": blobs}


def procedural_texture(rng: np.random.Generator, size: int = 256, kind: str | None = None):
    """A coloured procedural texture.

    The gray pattern is mapped between two random colours, with a third colour mixed in by a
    second noise field, then scaled to a random brightness.

    Args:
        rng: the random generator.
        size: side in texels.
        kind: one of :data:`PROCEDURAL_KINDS`, or None for a random one.

    Returns:
        ``(size, size, 3)`` float32 linear radiance in ``[0, 1]``.

    Raises:
        ValueError: an unknown kind.
    """
    if kind is None:
        kind = str(rng.choice(PROCEDURAL_KINDS))
    if kind not in _PATTERNS:
        raise ValueError(f"unknown texture kind {kind!r}; known kinds are {list(PROCEDURAL_KINDS)}")
    pattern = _PATTERNS[kind](rng, size)
    detail = fbm_noise(rng, size, octaves=3, persistence=0.7)
    pattern = _equalise(pattern + rng.uniform(0.1, 0.4) * detail)[..., None]
    mix = fbm_noise(rng, size, octaves=3)[..., None] * rng.uniform(0.0, 0.8)
    c0, c1, c2 = rng.uniform(0.03, 1.0, (3, 3)).astype(np.float32)
    # a dark and a bright colour, so every texture has contrast
    c0 *= rng.uniform(0.05, 0.35)
    c1 = np.maximum(c1, rng.uniform(0.5, 1.0))
    rgb = (1 - pattern) * c0 + pattern * c1
    rgb = (1 - 0.4 * mix) * rgb + 0.4 * mix * c2
    return np.clip(rgb * rng.uniform(0.6, 1.0), 0.0, 1.0).astype(np.float32)


@functools.cache
def load_photo(name: str) -> np.ndarray:
    """A ``skimage.data`` photograph as linear radiance, ``(h, w, 3)`` float32 in [0, 1].

    Raises:
        ValueError: a name outside :data:`PHOTO_NAMES`.
    """
    if name not in PHOTO_NAMES:
        raise ValueError(f"unknown photo {name!r}; known photos are {list(PHOTO_NAMES)}")
    import skimage.data

    image = np.asarray(getattr(skimage.data, name)())
    if image.dtype != np.uint8:
        image = (255 * (image - image.min()) / max(float(np.ptp(image)), 1e-9)).astype(np.uint8)
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    image = image[..., :3].astype(np.float32) / 255.0
    image = np.power(image, 2.2)
    image.setflags(write=False)
    return image


def photo_texture(rng: np.random.Generator, size: int = 256, name: str | None = None):
    """A random crop of a photograph, flipped/rotated at random and tinted slightly.

    Returns:
        ``(size, size, 3)`` float32 linear radiance in ``[0, 1]``.
    """
    if name is None:
        name = str(rng.choice(PHOTO_NAMES))
    photo = load_photo(name)
    h, w = photo.shape[:2]
    side = int(rng.uniform(0.45, 1.0) * min(h, w))
    y0 = int(rng.integers(0, h - side + 1))
    x0 = int(rng.integers(0, w - side + 1))
    crop = photo[y0 : y0 + side, x0 : x0 + side]
    crop = np.rot90(crop, int(rng.integers(0, 4)))
    if rng.random() < 0.5:
        crop = crop[:, ::-1]
    interp = cv2.INTER_AREA if side > size else cv2.INTER_LINEAR
    crop = cv2.resize(np.ascontiguousarray(crop), (size, size), interpolation=interp)
    tint = rng.uniform(0.8, 1.0, 3).astype(np.float32)
    # photographs are mostly dark once linearised: bring the mean to a random mid level
    scale = rng.uniform(0.25, 0.45) / max(float(crop.mean()), 1e-3)
    return np.clip(crop * tint * scale, 0.0, 1.0).astype(np.float32)


POOL_KINDS: tuple[str, ...] = ("procedural", "photo", "fine")
"""The texture kinds :func:`texture_square` makes and :class:`TexturePool` holds."""


def texture_square(rng: np.random.Generator, kind: str, size: int = 192) -> np.ndarray:
    """A ``(size, size, 3)`` float32 linear-radiance texture of ``kind`` (:data:`POOL_KINDS`:
    a procedural pattern, a photograph, or fine low-contrast 1/f-like noise)."""
    if kind == "procedural":
        return procedural_texture(rng, size)
    if kind == "photo":
        return photo_texture(rng, size)
    if kind == "fine":  # fine 1/f-like noise of low contrast, as on walls, wood or fabric
        colour = rng.uniform(0.05, 0.8, 3).astype(np.float32)
        detail = fbm_noise(rng, size, octaves=6, persistence=0.8)
        return (colour * (0.75 + 0.5 * detail)[..., None]).astype(np.float32)
    raise ValueError(f"unknown texture kind {kind!r}; known kinds are {list(POOL_KINDS)}")


class TexturePool:
    """Textures made once and reused with a random rotation, flip and tint: drawing a
    procedural texture or resampling a photograph costs milliseconds, reusing one
    microseconds. The pool is a function of its seed alone.

    Args:
        seed: the pool's seed.
        per_kind: textures made per kind.
        size: their side, texels.
    """

    def __init__(self, seed: int, *, per_kind: int = 48, size: int = 192) -> None:
        rng = np.random.default_rng([int(seed), 0x7E7])
        self.textures = {
            kind: [texture_square(rng, kind, size) for _ in range(per_kind)] for kind in POOL_KINDS
        }

    def draw(self, rng: np.random.Generator, kind: str) -> np.ndarray:
        """One texture of ``kind``, turned, flipped and tinted at random."""
        choices = self.textures[kind]
        square = np.rot90(choices[int(rng.integers(0, len(choices)))], int(rng.integers(0, 4)))
        if rng.random() < 0.5:
            square = square[:, ::-1]
        tint = rng.uniform(0.6, 1.4, 3).astype(np.float32)
        return np.clip(square * tint, 0.0, 1.0).astype(np.float32)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Linear (Rec. 709) luminance ``0.2126 R + 0.7152 G + 0.0722 B`` of ``(..., 3)`` radiance.

    Examples:
        >>> float(luminance(np.ones((1, 3), np.float32))[0])
        1.0
    """
    weights = np.array([0.2126, 0.7152, 0.0722], np.float32)
    return (np.asarray(rgb, np.float32) @ weights).astype(np.float32)


def gradient_kurtosis(gray: np.ndarray) -> float:
    """Excess kurtosis of the horizontal differences of a ``(h, w)`` image.

    Natural photographs have heavy-tailed gradients (large values, often > 5); the procedural
    textures are closer to Gaussian (near 0-3). A statistic that tells the families apart.
    """
    g = np.diff(np.asarray(gray, np.float64), axis=1).ravel()
    g = g - g.mean()
    m2 = float(np.mean(g**2))
    return float(np.mean(g**4) / (m2 * m2) - 3.0) if m2 > 0 else 0.0


def _equalise(a: np.ndarray) -> np.ndarray:
    """Histogram equalisation: the ranks of ``a``'s values, scaled to [0, 1]."""
    flat = a.ravel()
    ranks = np.empty(flat.size, np.float32)
    ranks[np.argsort(flat, kind="stable")] = np.arange(flat.size, dtype=np.float32)
    return (ranks / max(flat.size - 1, 1)).reshape(a.shape)


def _normalise(a: np.ndarray) -> np.ndarray:
    a = a.astype(np.float32)
    low, high = float(a.min()), float(a.max())
    return (a - low) / (high - low) if high > low else np.zeros_like(a)
