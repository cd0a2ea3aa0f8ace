"""The simulated stereo rig: two rectified pinhole cameras side by side.

The left camera (intensity) sits at the origin, looking along +Z; the right camera (events) is
``baseline_m`` to its right (+X). A point at depth ``Z`` metres appears ``d = f·B / Z`` pixels
further left in the right view: ``x_r = x_l - d`` (``docs/conventions.md``).

Presets choose the focal length from the sensor width (a horizontal field of view of about
70°) and the baseline so that the nearest objects of the scene families (about 0.65 m) give
the disparities quoted below, in line with the paper's maximum of 41 px.

========  =========  ========  ==========  ======================
preset    H x W      focal px  baseline m  disparity at 0.65 m
========  =========  ========  ==========  ======================
cpu       128 x 160  115       0.16        28.3 px
davis240  180 x 240  173       0.12        31.9 px
davis346  260 x 346  250       0.10        38.5 px
dsec      480 x 640  460       0.06        42.5 px
========  =========  ========  ==========  ======================
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class StereoRig:
    """A rectified stereo pair of identical pinhole cameras.

    Args:
        height: image rows of both cameras.
        width: image columns of both cameras.
        focal_px: focal length in pixels (square pixels).
        baseline_m: distance between the optical centres, metres (right camera at +X).
        cx: principal point column, pixels.
        cy: principal point row, pixels.

    Examples:
        >>> rig = StereoRig.preset("cpu")
        >>> (rig.height, rig.width), round(float(rig.disparity(0.65)), 1)
        ((128, 160), 28.3)
    """

    height: int
    width: int
    focal_px: float
    baseline_m: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if self.height <= 0 or self.width <= 0:
            raise ValueError(f"rig size must be positive, got {self.height}x{self.width}")
        if self.focal_px <= 0 or self.baseline_m <= 0:
            raise ValueError(
                f"focal_px and baseline_m must be positive, got {self.focal_px}, {self.baseline_m}"
            )

    @property
    def focal_baseline(self) -> float:
        """``f·B`` in pixel·metres: disparity times depth."""
        return float(self.focal_px * self.baseline_m)

    def disparity(self, depth_m: np.ndarray | float) -> np.ndarray:
        """Disparity in pixels, ``f·B / Z``, of depth ``Z`` in metres (any shape)."""
        return self.focal_baseline / np.asarray(depth_m, dtype=np.float64)

    def depth(self, disparity_px: np.ndarray | float) -> np.ndarray:
        """Depth in metres, ``f·B / d``, of disparity ``d`` in pixels (any shape)."""
        return self.focal_baseline / np.asarray(disparity_px, dtype=np.float64)

    def intrinsics(self) -> np.ndarray:
        """The ``(3, 3)`` float64 camera matrix ``K`` (the same for both cameras)."""
        return np.array(
            [[self.focal_px, 0.0, self.cx], [0.0, self.focal_px, self.cy], [0.0, 0.0, 1.0]]
        )

    def to_dict(self) -> dict[str, float | int]:
        """The calibration as plain numbers (stored as HDF5 attributes)."""
        return asdict(self)

    @classmethod
    def preset(cls, name: str) -> StereoRig:
        """One of the named rigs: ``cpu``, ``davis240``, ``davis346``, ``dsec``.

        Raises:
            ValueError: an unknown name (the message lists the known ones).
        """
        if name not in _PRESETS:
            raise ValueError(f"unknown rig preset {name!r}; known presets are {sorted(_PRESETS)}")
        height, width, focal_px, baseline_m = _PRESETS[name]
        return cls(
            height=height,
            width=width,
            focal_px=focal_px,
            baseline_m=baseline_m,
            cx=(width - 1) / 2.0,
            cy=(height - 1) / 2.0,
        )

    def resized(self, height: int, width: int) -> StereoRig:
        """The same field of view and baseline at another image size (focal length scaled by
        the width ratio, principal point moved with it); disparities scale with the width.

        Examples:
            >>> StereoRig.preset("cpu").resized(64, 80).focal_px
            57.5
        """
        scale = width / self.width
        return StereoRig(
            height=int(height),
            width=int(width),
            focal_px=self.focal_px * scale,
            baseline_m=self.baseline_m,
            cx=(self.cx + 0.5) * scale - 0.5,
            cy=(self.cy + 0.5) * height / self.height - 0.5,
        )

    @staticmethod
    def preset_names() -> list[str]:
        """The known preset names, sorted."""
        return sorted(_PRESETS)


# name: (height, width, focal_px, baseline_m)
_PRESETS: dict[str, tuple[int, int, float, float]] = {
    "cpu": (128, 160, 115.0, 0.16),
    "davis240": (180, 240, 173.0, 0.12),
    "davis346": (260, 346, 250.0, 0.10),
    "dsec": (480, 640, 460.0, 0.06),
}
