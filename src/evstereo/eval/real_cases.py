"""Cases of the real-image benchmark: a real left image, right events simulated from the real
right image, and real ground truth.

A case is one scene of a folder of Middlebury scenes (:mod:`evstereo.data.middlebury`) at one
scale, with right-view events made by moving the real right image along one motion
(:mod:`evstereo.sim.moving_image`) through one simulator preset. The trajectory ends at the
rectified pose, so the pair's ground-truth disparity holds for the events' last window, which
ends at :attr:`RealCase.t_end_us`.

:data:`DEFAULT_SCALES` are the scales at which each scene's disparities fit the shipped models'
range (48 px at most) and their trained size (128x160): cones and teddy at 160 and 224 columns,
tsukuba at 192 and 288.

Examples:
    >>> case = build_case(data / "middlebury2003-cones", "pan", "clean", 160 / 450)  # doctest: +SKIP
    >>> case.left.shape, len(case.events) > 0  # doctest: +SKIP
    ((133, 160, 3), True)
"""

from __future__ import annotations

import itertools
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evstereo.data.middlebury import StereoPair, read_middlebury, rescale_pair
from evstereo.errors import ConfigError
from evstereo.events.container import Events
from evstereo.sim.moving_image import MOTIONS, Trajectory, events_of_moving_image, trajectory

DEFAULT_SCALES: dict[str, tuple[float, ...]] = {
    "middlebury2003-cones": (160 / 450, 224 / 450),
    "middlebury2003-teddy": (160 / 450, 224 / 450),
    "middlebury-tsukuba": (192 / 384, 288 / 384),
}
"""Scene folder name -> scale factors of the benchmark."""

DEFAULT_PRESETS = ("clean", "noisy")
DEFAULT_DURATION_MS = 300.0
"""Long enough for the 5 history windows of 50 ms before the frame's own window."""


@dataclass(frozen=True)
class RealCase:
    """One benchmark case.

    Attributes:
        scene: the scene folder's name.
        motion: the right camera's motion (:data:`~evstereo.sim.moving_image.MOTIONS`).
        preset: the simulator preset.
        scale: the factor applied to the scene's full size.
        pair: the rescaled real pair (left, right, ground truth).
        events: the right sensor's events, ``H`` x ``W`` as the pair, times in
            ``[0, t_end_us)``.
        t_end_us: the end (exclusive) of the events' last window: the pair's instant.
        path: the right image's trajectory.
    """

    scene: str
    motion: str
    preset: str
    scale: float
    pair: StereoPair
    events: Events
    t_end_us: int
    path: Trajectory

    @property
    def name(self) -> str:
        """``<scene>/<motion>/<preset>/<H>x<W>``."""
        H, W = self.pair.shape
        return f"{self.scene}/{self.motion}/{self.preset}/{H}x{W}"

    @property
    def left(self) -> np.ndarray:
        """``(H, W, 3)`` float32 RGB in [0, 1]."""
        return self.pair.left

    @property
    def disparity(self) -> np.ndarray:
        """``(H, W)`` float32 left-view ground truth, NaN unknown."""
        return self.pair.disparity_left


def case_seed(scene: str, motion: str, preset: str, scale: float, seed: int = 0) -> int:
    """A seed that differs for every case (stable across runs and machines)."""
    return zlib.crc32(f"{scene}|{motion}|{preset}|{scale:.6f}|{seed}".encode())


def build_case(
    folder: str | Path,
    motion: str,
    preset: str,
    scale: float,
    *,
    duration_ms: float = DEFAULT_DURATION_MS,
    seed: int = 0,
    pair: StereoPair | None = None,
) -> RealCase:
    """Read the scene in ``folder`` (or use ``pair``, already at full size), rescale it and
    simulate its right events along ``motion``.

    Raises:
        FormatError: not a Middlebury scene folder.
        ConfigError: unknown motion or preset, bad scale.
    """
    full = pair if pair is not None else read_middlebury(folder)
    scaled = rescale_pair(full, scale)
    H, W = scaled.shape
    s = case_seed(full.name, motion, preset, scale, seed)
    path = trajectory(motion, H, W, duration_ms=duration_ms, seed=s)
    events = events_of_moving_image(scaled.right, path, preset=preset, seed=s)
    return RealCase(
        scene=full.name,
        motion=motion,
        preset=preset,
        scale=float(scale),
        pair=scaled,
        events=events,
        t_end_us=int(path.t_us[-1]) + 1,
        path=path,
    )


def iter_cases(
    data_dir: str | Path,
    *,
    scenes: Sequence[str] | None = None,
    motions: Sequence[str] = MOTIONS,
    presets: Sequence[str] = DEFAULT_PRESETS,
    scales: dict[str, Sequence[float]] | None = None,
    seed: int = 0,
) -> Iterator[RealCase]:
    """Every case of the grid scenes x scales x motions x presets, scene by scene.

    Args:
        data_dir: a folder holding the scene folders.
        scenes: scene folder names (default: those of :data:`DEFAULT_SCALES` present).
        scales: scene -> scale factors (default :data:`DEFAULT_SCALES`; 1.0 for others).

    Raises:
        ConfigError: a named scene is missing, or no scene is found.
    """
    data_dir = Path(data_dir)
    scales = dict(DEFAULT_SCALES if scales is None else scales)
    if scenes is None:
        scenes = [name for name in DEFAULT_SCALES if (data_dir / name).is_dir()]
        if not scenes:
            raise ConfigError(
                f"no Middlebury scene folder ({', '.join(DEFAULT_SCALES)}) under {data_dir}"
            )
    for scene in scenes:
        if not (data_dir / scene).is_dir():
            raise ConfigError(f"no scene folder {scene} under {data_dir}")
        full = read_middlebury(data_dir / scene)
        for scale, motion, preset in itertools.product(scales.get(scene, (1.0,)), motions, presets):
            yield build_case(data_dir / scene, motion, preset, scale, seed=seed, pair=full)
