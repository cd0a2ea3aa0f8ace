"""``edge-sgbm``: a classical cross-modal matcher, the floor under every learned stereo model.

An event camera fires where the log intensity changes, so over a short window of motion the
per-pixel event activity follows the log-intensity gradient of the scene. Both views are
therefore turned into one representation and matched by OpenCV's semi-global matching
(:class:`~evstereo.eval.sgbm.SgbmMatcher`):

* left: the magnitude of the gradient of ``log(gray + 1/255)`` (Sobel 3x3 after a Gaussian of
  ``sigma_px``), scaled so that its ``quantile`` maps to 255;
* right: an event image of the window ``[t_end - window, t_end)``:

  - ``count``: the number of events per pixel (both polarities), Gaussian-smoothed like the
    left;
  - ``time-surface``: ``exp(-(t_end - t_last) / tau)`` with ``t_last`` the pixel's latest event
    and ``tau`` a quarter of the window (0 where no event fired), smoothed likewise;

  scaled by its own ``quantile`` to 255.

The defaults (``count``, SGBM block 11) were chosen over the time surface and blocks 5-11 on the
synthetic validation split (``configs/sim/synth-target-val.yaml``) by
``scripts/tune_edge_sgbm.py``, which also reports both event images on the test split; never
on the test split or the real pairs.

Holes (SGBM's unmatched pixels, left-right check failures, speckles) are filled along the row
with the background (:func:`~evstereo.eval.sgbm.fill_invalid_horizontal`) by default, so the
output is dense; with ``fill=False`` they are NaN.

Examples:
    >>> matcher = EdgeSgbm(max_disp_px=48)
    >>> d_left, d_right = matcher.predict(left_rgb, right_events)  # doctest: +SKIP
    >>> d_left.shape == d_right.shape  # doctest: +SKIP
    True
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import cv2
import numpy as np
import torch

from evstereo.errors import ConfigError, ShapeError
from evstereo.eval.sgbm import SGBM_DEFAULT_MAX_DISP_PX, SgbmMatcher, fill_invalid_horizontal
from evstereo.events.container import Events
from evstereo.events.representations import to_count_image
from evstereo.inputs import ModelInputs
from evstereo.inputs.front_end import checked_window

EventImage = Literal["count", "time-surface"]
EVENT_IMAGES: tuple[str, ...] = ("count", "time-surface")
EDGE_SGBM_WINDOW_MS = 50.0
"""The default event window: the shipped models' 50 ms."""


def _to_gray_float(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim == 3 and image.shape[2] == 3:
        gray = image.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    elif image.ndim == 2:
        gray = image.astype(np.float64)
    else:
        raise ShapeError(f"left must be an (H, W) or (H, W, 3) image, got shape {image.shape}")
    if image.dtype == np.uint8:
        gray = gray / 255.0
    elif image.dtype == np.uint16:
        gray = gray / 65535.0
    if not np.all(np.isfinite(gray)):
        raise ShapeError("left holds NaN or infinite values")
    return np.clip(gray, 0.0, 1.0)


def _scaled_uint8(values: np.ndarray, quantile: float) -> np.ndarray:
    """``values`` (>= 0) scaled so that the ``quantile`` of its non-zero cells maps to 255."""
    positive = values[values > 0]
    q = float(np.quantile(positive, quantile)) if positive.size else 1.0
    q = q if q > 0 else 1.0
    return np.rint(np.clip(values / q, 0.0, 1.0) * 255.0).astype(np.uint8)


def _smooth(image: np.ndarray, sigma_px: float) -> np.ndarray:
    if sigma_px <= 0:
        return image
    return cv2.GaussianBlur(image, (0, 0), sigmaX=sigma_px, borderType=cv2.BORDER_REFLECT101)


def log_gradient_magnitude(left: np.ndarray, *, sigma_px: float = 1.0) -> np.ndarray:
    """``|grad log(gray + 1/255)|`` of an intensity image (Sobel, after a Gaussian).

    Args:
        left: ``(H, W)`` or ``(H, W, 3)``, uint8, uint16 or float in [0, 1].
        sigma_px: the Gaussian's standard deviation, pixels (0: none).

    Returns:
        ``(H, W)`` float32 >= 0, in log units per pixel.
    """
    log = np.log(_to_gray_float(left) + 1.0 / 255.0).astype(np.float32)
    log = _smooth(log, sigma_px)
    gx = cv2.Sobel(log, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REFLECT101) / 8.0
    gy = cv2.Sobel(log, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REFLECT101) / 8.0
    return np.sqrt(gx * gx + gy * gy)


def event_image(
    events: Events, t_end_us: int, window_us: int, kind: EventImage = "count"
) -> np.ndarray:
    """The ``(H, W)`` float32 event image of the window ``[t_end - window, t_end)``.

    ``count``: events per pixel, both polarities. ``time-surface``: ``exp(-(t_end - t_last) /
    (window / 4))`` at pixels with an event, 0 elsewhere.

    Raises:
        ConfigError: an unknown ``kind`` or a window not > 0.
    """
    if kind not in EVENT_IMAGES:
        raise ConfigError(f"unknown event image {kind!r}; known: {list(EVENT_IMAGES)}")
    if window_us <= 0:
        raise ConfigError(f"the event window must be > 0 us, got {window_us}")
    H, W = events.height, events.width
    window = events.window(int(t_end_us) - int(window_us), int(t_end_us))
    if kind == "count":
        return to_count_image(window).sum(axis=0)
    index = np.multiply(window.y, W, dtype=np.intp) + window.x
    # events are sorted by time: a pixel's latest is its first occurrence in reverse order
    pixels, first = np.unique(index[::-1], return_index=True)
    last = np.full(H * W, -np.inf)
    last[pixels] = window.t[::-1][first]
    tau = window_us / 4.0
    surface = np.exp(-(float(t_end_us) - last) / tau)  # 0 where no event (t_last = -inf)
    return surface.reshape(H, W).astype(np.float32)


@dataclass(frozen=True)
class EdgeSgbm:
    """SGBM of the left log-gradient magnitude against an event image of the right window.

    Attributes:
        max_disp_px: the disparity search range, pixels.
        event_image: ``count`` or ``time-surface`` (see the module docstring).
        window_ms: the default event window before ``t_end``, milliseconds.
        sigma_px: Gaussian smoothing of both images, pixels.
        quantile: the quantile of each image's non-zero cells that maps to 255.
        block_size: SGBM's block side.
        fill: fill SGBM's holes along the row (dense output); False leaves them NaN.
        name: the name reports give it.
    """

    max_disp_px: float = SGBM_DEFAULT_MAX_DISP_PX
    event_image: EventImage = "count"
    window_ms: float = EDGE_SGBM_WINDOW_MS
    sigma_px: float = 1.0
    quantile: float = 0.98
    block_size: int = 11
    fill: bool = True
    name: str = "edge-sgbm"

    def __post_init__(self) -> None:
        if self.event_image not in EVENT_IMAGES:
            raise ConfigError(
                f"unknown event image {self.event_image!r}; known: {list(EVENT_IMAGES)}"
            )
        if not self.window_ms > 0:
            raise ConfigError(f"window_ms must be > 0, got {self.window_ms}")
        if not 0 < self.quantile <= 1:
            raise ConfigError(f"quantile must be in (0, 1], got {self.quantile}")
        if self.sigma_px < 0:
            raise ConfigError(f"sigma_px must be >= 0, got {self.sigma_px}")
        self.matcher  # noqa: B018 - checks max_disp_px and block_size now

    @property
    def matcher(self) -> SgbmMatcher:
        """The SGBM behind it (no histogram equalisation: both images are already scaled)."""
        return SgbmMatcher(
            max_disp_px=float(self.max_disp_px),
            block_size=self.block_size,
            equalize=False,
            fill=False,
        )

    def params(self) -> dict[str, object]:
        """Everything that defines the matcher, for reports."""
        return {
            "event_image": self.event_image,
            "window_ms": self.window_ms,
            "sigma_px": self.sigma_px,
            "quantile": self.quantile,
            **self.matcher.params(),
            "invalid": "filled_horizontal" if self.fill else "nan",
        }

    def describe(self) -> str:
        """``edge-sgbm (log-gradient vs <event image>)``."""
        return f"{self.name} (log-gradient vs {self.event_image})"

    @property
    def inputs(self) -> ModelInputs:
        """What a data set must give it (the :class:`~evstereo.eval.matcher.Matcher`
        protocol): the window's events; the voxel fields are the loader's defaults."""
        return ModelInputs(left_channels=1, right="voxel", window_ms=float(self.window_ms))

    @property
    def right_label(self) -> str:
        """How reports name its right input."""
        return f"events ({self.event_image})"

    note = "the right window's event image against the left log-gradient"

    def report(self) -> dict[str, object]:
        """Its parameters, for evaluation reports."""
        return self.params()

    def disparity(
        self,
        left: np.ndarray,
        events: Events,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
    ) -> np.ndarray:
        """``D^l`` ``(H, W)`` float32 of one rectified pair (see :meth:`predict`)."""
        return self.predict(left, events, t_end_us=t_end_us, window_ms=window_ms, both=False)[0]

    def disparity_batch(self, batch: Mapping[str, Any]) -> torch.Tensor:
        """``D^l`` ``(N, 1, H, W)`` float32 of a collated
        :class:`~evstereo.data.SyntheticStereo` batch (its ``right_events`` and ``t_us``)."""
        out = []
        for i, events in enumerate(batch["right_events"]):
            left = batch["left"][i].permute(1, 2, 0).numpy()
            t_end = int(batch["t_us"][i])
            out.append(torch.from_numpy(self.disparity(left, events, t_end_us=t_end)))
        return torch.stack(out)[:, None]

    def images(
        self, left: np.ndarray, events: Events, t_end_us: int, window_us: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The two ``(H, W)`` uint8 images SGBM matches."""
        edges = log_gradient_magnitude(left, sigma_px=self.sigma_px)
        activity = _smooth(
            event_image(events, t_end_us, window_us, self.event_image), self.sigma_px
        )
        return _scaled_uint8(edges, self.quantile), _scaled_uint8(activity, self.quantile)

    def predict(
        self,
        left: np.ndarray,
        events: Events,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
        both: bool = True,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``(D^l, D^r)`` of one rectified pair (the :class:`StereoPipeline` interface).

        Args:
            left: ``(H, W, 3)`` RGB or ``(H, W)`` gray, uint8 or float in [0, 1].
            events: the right sensor's events on the same ``H`` x ``W`` grid.
            t_end_us: the window's end (exclusive); default just after the last event.
            window_ms: the window's length; default :attr:`window_ms`.
            both: also match the mirrored pair for ``D^r`` (what ``evstereo align`` needs).

        Returns:
            ``(disparity_left, disparity_right)``: each ``(H, W)`` float32 pixels >= 0 (NaN
            holes when ``fill`` is False); ``disparity_right`` on the right grid, from the
            mirrored pair (the event image as the left view), or None unless ``both``.

        Raises:
            ShapeError: the image and the event sensor differ in size.
            EmptyWindowError: no event in the window.
        """
        image = np.asarray(left)
        if image.ndim not in (2, 3):
            raise ShapeError(f"left must be (H, W) or (H, W, 3), got shape {image.shape}")
        H, W = image.shape[:2]
        if (events.height, events.width) != (H, W):
            raise ShapeError(
                f"the left image is {H}x{W} but the event sensor is {events.height}x"
                f"{events.width}; rectify the pair to one size first (`evstereo rectify`)"
            )
        t_end, window_us = checked_window(
            events,
            window_ms=window_ms if window_ms is not None else self.window_ms,
            t_end_us=t_end_us,
        )
        left8, right8 = self.images(image, events, t_end, window_us)
        d_left = self._finish(self.matcher.match(left8, right8))
        if not both:
            return d_left, None
        mirrored = self.matcher.match(
            np.ascontiguousarray(right8[:, ::-1]), np.ascontiguousarray(left8[:, ::-1])
        )
        return d_left, np.ascontiguousarray(self._finish(mirrored)[:, ::-1])

    def _finish(self, disparity: np.ndarray) -> np.ndarray:
        return (fill_invalid_horizontal(disparity) if self.fill else disparity).astype(np.float32)


__all__ = [
    "EVENT_IMAGES",
    "EdgeSgbm",
    "event_image",
    "log_gradient_magnitude",
]
