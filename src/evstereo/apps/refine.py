"""Refine a right-view disparity for event alignment by matching the events to the intensity
image's edges.

A stereo network's ``D^r`` is judged by its error over all pixels; alignment needs it right at
the pixels that fire, and there its errors are largest (object borders, thin structures). The
events of an exposure and the intensity frame of that exposure share a structure: a pixel fires
where an edge moves across it, and in the frame those are the pixels of large gradient (in a
blurred frame, the edge's ramp, which the events of the exposure fill). So the events' count
image on the right grid, moved by the right disparity, should fall on the left image's gradient
magnitude. :func:`refine_right_disparity` searches, for every right pixel, the integer disparity
``d`` that maximises that agreement over a window,

    S(x, d) = sum_w C(x + w) G(x + w + d) / sqrt(sum_w C(x + w)^2 · sum_w G(x + w + d)^2)
              - prior_weight · min(|d - D^r(x)|, prior_cap_px),

with ``C`` the count of events per right pixel, ``G = |∇ gray(left)|`` (3x3 Sobel) sampled at
column ``x + d``, ``w`` over a ``window_px`` square, and ``d`` within the range of ``D^r`` over
the ``2 window_px - 1`` square around ``x`` widened by ``prior_cap_px`` (a foreground that
spilled over the background has the background's value nearby; a global range invites
spurious peaks on scenes of wide disparity range). The second term keeps the network's value
where the events say little; pixels whose window holds no event keep ``D^r`` as it is. The
chosen disparities are median-filtered (5x5) against isolated wrong picks. This is block matching
between the two modalities' edge maps, started from and pulled towards the network: what the
network learnt for the whole image, the events correct where they are.

The refined map is for moving events, not a better depth map: it has integer values, and its
error over all pixels can be larger than the network's. The cue holds when the events are those
of the frame's exposure (a blurred frame) or centred on a sharp frame's time; events that end
at the frame's time sit, on average, half their motion away from its edges. It helps where the
prior is poor at the events, as a network's is at object borders, and it can degrade a prior
that is already within a pixel: on Middlebury scenes with events simulated from the real right
image it brings half of a 3 px-biased prior's event pixels within a pixel, but it also moves
the pixels of a nearly right prior (``docs/applications.md``, ``tests/apps/test_app_refine.py``).

Glossary: ``H``, ``W`` rows and columns; ``x`` a right pixel, ``d`` a candidate disparity.
"""

from __future__ import annotations

import cv2
import numpy as np

from evstereo.apps.edi import check_image, to_gray
from evstereo.errors import ShapeError
from evstereo.events.container import Events
from evstereo.events.representations import to_count_image

DEFAULT_WINDOW_PX = 45
DEFAULT_PRIOR_WEIGHT = 0.005
DEFAULT_PRIOR_CAP_PX = 6.0
MEDIAN_PX = 5
"""Defaults chosen on a validation set of the alignment benchmark (seed 901), not on the
benchmark's own sequences: ``scripts/tune_alignment_refinement.py``,
``docs/results/alignment_tuning.md``."""


def event_count_image(events: Events) -> np.ndarray:
    """``(H, W)`` float32 number of events per pixel, both polarities."""
    return to_count_image(events).sum(axis=0)


def gradient_magnitude_image(image: np.ndarray) -> np.ndarray:
    """``(H, W)`` float32 ``|∇ gray|`` of an ``(H, W)`` or ``(H, W, 3)`` image (3x3 Sobel)."""
    gray = np.ascontiguousarray(to_gray(image), dtype=np.float32)
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
    return np.sqrt(gx * gx + gy * gy)


def refine_right_disparity(
    disparity_right: np.ndarray,
    events: Events,
    left_image: np.ndarray,
    *,
    window_px: int = DEFAULT_WINDOW_PX,
    prior_weight: float = DEFAULT_PRIOR_WEIGHT,
    prior_cap_px: float = DEFAULT_PRIOR_CAP_PX,
) -> np.ndarray:
    """``D^r`` refined at the pixels that fire, for :func:`evstereo.apps.align_events`.

    Args:
        disparity_right: ``(H, W)`` float ``D^r`` on the right grid, pixels, NaN = invalid
            (a network's prediction, the prior).
        events: right-view events on the ``H`` x ``W`` sensor; for deblurring, those of the
            left frame's exposure (the ones that will be moved).
        left_image: the left frame, ``(H, W)`` gray or ``(H, W, 3)`` RGB, float in ``[0, 1]``
            or uint8; sharp or blurred.
        window_px: side of the matching window, odd, pixels.
        prior_weight: weight of the pull towards ``D^r`` (NCC units per pixel of difference).
        prior_cap_px: the pull stops growing beyond this difference, pixels.

    Returns:
        ``(H, W)`` float32: integer disparities where a window holds events, ``D^r`` elsewhere,
        NaN where ``D^r`` is NaN.

    Raises:
        ShapeError: the disparity or the image is not on the events' sensor grid, or the image
            is not ``(H, W)`` / ``(H, W, 3)`` real.
        ValueError: an even or non-positive window, a negative weight, a non-positive cap.

    Examples:
        >>> img = np.zeros((8, 12), np.float32); img[:, 7:] = 1.0  # an edge at column 7
        >>> ev = Events(x=[4] * 8, y=list(range(8)), t=range(8), p=[1] * 8, height=8, width=12)
        >>> d = refine_right_disparity(np.full((8, 12), 1.0), ev, img, window_px=5)
        >>> float(d[4, 4])  # the events of column 4 belong to the edge at 6..7: D^r = 2 or 3
        2.0
    """
    d_prior = np.asarray(disparity_right, dtype=np.float32)
    sensor = (events.height, events.width)
    if d_prior.shape != sensor:
        raise ShapeError(
            f"disparity_right must be on the events' {sensor[0]}x{sensor[1]} grid, got shape "
            f"{d_prior.shape}"
        )
    image = check_image(left_image, sensor, "left_image")
    if window_px < 1 or window_px % 2 == 0:
        raise ValueError(f"window_px must be a positive odd number, got {window_px}")
    if not prior_weight >= 0 or not prior_cap_px > 0:
        raise ValueError(
            f"prior_weight must be >= 0 and prior_cap_px > 0, got {prior_weight} and {prior_cap_px}"
        )
    valid = np.isfinite(d_prior)
    if not valid.any() or len(events) == 0:
        return d_prior.copy()

    def window_sum(a: np.ndarray) -> np.ndarray:
        return cv2.boxFilter(a, -1, (window_px, window_px), normalize=False,
                             borderType=cv2.BORDER_REFLECT)  # fmt: skip

    counts = event_count_image(events)
    edges = gradient_magnitude_image(image)
    count_energy = window_sum(counts * counts)
    prior = np.where(valid, d_prior, 0.0).astype(np.float32)
    low = int(np.floor(d_prior[valid].min() - prior_cap_px))
    high = int(np.ceil(d_prior[valid].max() + prior_cap_px))
    # each pixel searches the range of D^r around it, widened by the cap
    around = np.ones((2 * window_px - 1,) * 2, np.uint8)
    lowest = cv2.erode(np.where(valid, d_prior, np.inf).astype(np.float32), around) - prior_cap_px
    highest = (
        cv2.dilate(np.where(valid, d_prior, -np.inf).astype(np.float32), around) + prior_cap_px
    )
    best_score = np.full(sensor, -np.inf, np.float32)
    best = prior.copy()
    for d in range(low, high + 1):
        shifted = _shift_columns(edges, d)  # G(y, x + d) on the right grid
        ncc = window_sum(counts * shifted) / np.sqrt(count_energy * window_sum(shifted**2) + 1e-12)
        score = ncc - prior_weight * np.minimum(np.abs(d - prior), prior_cap_px)
        better = (score > best_score) & (d >= lowest) & (d <= highest)
        best_score[better] = score[better]
        best[better] = d
    best = cv2.medianBlur(best, MEDIAN_PX)
    refined = np.where(count_energy > 0, best, prior)
    return np.where(valid, refined, np.nan).astype(np.float32)


def _shift_columns(image: np.ndarray, d: int) -> np.ndarray:
    """``out[:, x] = image[:, x + d]``, zero where ``x + d`` falls outside."""
    out = np.zeros_like(image)
    width = image.shape[1]
    if d >= 0:
        if d < width:
            out[:, : width - d] = image[:, d:]
    elif -d < width:
        out[:, -d:] = image[:, : width + d]
    return out
