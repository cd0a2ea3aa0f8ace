"""Loss landscapes: each matching loss as the right view is shifted around a reference alignment.

The study of the paper's Figure 3 (Gu, Zhou, Chu et al. 2022): for one intensity image ``I^l`` and
one right-view modality ``I^r`` (a reconstruction, a voxel grid, an event image), warp the right
view to the left by the reference disparity plus a constant shift and evaluate a loss:

    V_loss(dx, dy) = mean_{x in M} e_loss(I^l, R_{dx,dy})(x),
    R_{dx,dy}(x, y) = I^r(x - D(x, y) - dx, y + dy)

(bilinear, :func:`evstereo.geometry.sample_at_offset`; ``dx > 0`` means "more disparity").
``e_loss`` is a per-pixel error (:data:`LOSSES`); ``M`` is one fixed set of pixels for every
shift: the reference is known, the match stays inside the right image at every shift of the
grid, and, where the right disparity is known, the pixel passes the losses' left-right check
(:func:`evstereo.losses.occlusion_mask`). Both views are reduced to their channel mean first, as
``L_gd`` does for views of different channel counts.

:func:`summarize` reads a landscape's row ``dy = 0`` (the curve): the shift of its minimum, its
depth and the width of its basin (defined there; ``docs/losses.md`` has the same definitions).

Examples:
    >>> img = torch.rand(1, 1, 24, 40)
    >>> d = torch.full((1, 1, 24, 40), 3.0)
    >>> right = sample_at_offset(img, d)[0]  # right(x) = left(x + 3): disparity 3
    >>> grid = ShiftGrid(max_x_px=2.0, step_x_px=1.0, max_y_px=0.0)
    >>> maps = compute_landscapes(img, right, d, losses=("l1",), grid=grid)
    >>> round(summarize(maps["l1"]).argmin_x_px, 1)
    0.0
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from evstereo.errors import ConfigError, ShapeError
from evstereo.eval.landscape_costs import LOSSES, CostSettings, loss_values
from evstereo.geometry import sample_at_offset
from evstereo.losses import occlusion_mask

PAPER_LOSSES: tuple[str, ...] = ("l1", "l1_grad", "ssim", "ssim_grad")
"""The four losses of the paper's figure."""

CLEAR_BASIN_MAX_OFFSET_PX = 0.5
CLEAR_BASIN_MIN_DEPTH = 0.05
"""A loss has its minimum at the alignment "with a clear basin" when its curve's minimum is
within 0.5 px of shift 0 and its depth (:class:`LandscapeSummary`) is at least 0.05: the
alignment removes at least 5 % of the loss seen 2 px off."""


@dataclass(frozen=True)
class ShiftGrid:
    """The shifts of a landscape, pixels.

    The curve: ``dx`` in ``[-max_x, max_x]`` by ``step_x`` at ``dy = 0``. The heat map: ``dx``
    in the same range by ``heat_step_x`` (a multiple of ``step_x``) and ``dy`` in ``[-max_y,
    max_y]`` by ``step_y``. Every axis holds 0; ``max_y = 0`` gives the curve only.
    """

    max_x_px: float = 5.0
    step_x_px: float = 0.25
    max_y_px: float = 2.0
    step_y_px: float = 1.0
    heat_step_x_px: float = 1.0

    def __post_init__(self) -> None:
        if not (self.step_x_px > 0 and self.step_y_px > 0 and self.heat_step_x_px > 0):
            raise ConfigError(
                f"shift steps must be > 0, got step_x_px={self.step_x_px}, "
                f"step_y_px={self.step_y_px}, heat_step_x_px={self.heat_step_x_px}"
            )
        if not (self.max_x_px >= self.step_x_px and self.max_y_px >= 0):
            raise ConfigError(
                f"the horizontal range must hold one step and the vertical one be >= 0, got "
                f"max_x_px={self.max_x_px}, step_x_px={self.step_x_px}, max_y_px={self.max_y_px}"
            )
        ratio = self.heat_step_x_px / self.step_x_px
        if abs(ratio - round(ratio)) > 1e-6:
            raise ConfigError(
                f"heat_step_x_px ({self.heat_step_x_px}) must be a multiple of step_x_px "
                f"({self.step_x_px})"
            )

    @staticmethod
    def _axis(max_px: float, step_px: float) -> np.ndarray:
        n = int(np.floor(max_px / step_px + 1e-9))
        return np.arange(-n, n + 1, dtype=np.float64) * step_px

    @property
    def x_px(self) -> np.ndarray:
        """``(X,)`` horizontal shifts of the curve, ascending, 0 in the middle."""
        return self._axis(self.max_x_px, self.step_x_px)

    @property
    def heat_x_px(self) -> np.ndarray:
        """``(X',)`` horizontal shifts of the heat map."""
        return self._axis(self.max_x_px, self.heat_step_x_px)

    @property
    def y_px(self) -> np.ndarray:
        """``(Y,)`` vertical shifts of the heat map, ascending, 0 in the middle."""
        return self._axis(self.max_y_px, self.step_y_px)


@dataclass(frozen=True)
class Landscape:
    """One loss over a shift grid (values are mean errors: lower = better match).

    Attributes:
        loss: its name (:data:`LOSSES`).
        x_px: ``(X,)`` horizontal shifts of the curve, pixels.
        curve: ``(X,)`` float64 values at ``(x_px, 0)``.
        heat_x_px: ``(X',)`` and y_px: ``(Y,)`` the heat map's shifts, pixels.
        heat: ``(Y, X')`` float64 values at ``(heat_x_px, y_px)``.
        pixels: the number of pixels ``|M|`` averaged over.
    """

    loss: str
    x_px: np.ndarray
    curve: np.ndarray
    heat_x_px: np.ndarray
    y_px: np.ndarray
    heat: np.ndarray
    pixels: int


@dataclass(frozen=True)
class LandscapeSummary:
    """What :func:`summarize` reads off a landscape (shifts in pixels).

    Attributes:
        argmin_x_px: the curve's minimum, refined by a parabola through it and its neighbours.
        argmin_xy_px: ``(dx, dy)`` of the heat map's minimum (no refinement).
        depth: ``(V_o - V(0)) / V_o`` with ``V_o = min(V(-o), V(+o))``, ``o`` the depth offset
            (2 px): the share of the loss seen ``o`` px off that the alignment removes (every
            loss here is >= 0); 1 when ``V(0) = 0``, near 0 for a curve that is flat against its
            own level, negative when a neighbour at ``o`` lies below ``V(0)``; 0 when
            ``V_o <= 0``.
        basin_width_px: ``b - a`` for the basin ``[a, b]`` around the curve's minimum ``s*``:
            walking outward from ``s*`` over the shifts ``s* + k * basin_step`` (1 px: the
            phase of ``s*``, so that the dips bilinear interpolation makes at fractional shifts
            of a noisy view do not end a basin) the curve never falls more than ``tolerance *
            (max V - min V)`` (5 %) below the highest value met so far; ``a`` and ``b`` are
            where that highest value is met (the crests).
        basin_open: the walk reached an end of the grid on either side (the basin may be
            wider than measured).
        value_at_zero: ``V(0)``; value_range: ``max V - min V`` on the curve.
    """

    loss: str
    argmin_x_px: float
    argmin_xy_px: tuple[float, float]
    depth: float
    basin_width_px: float
    basin_open: bool
    value_at_zero: float
    value_range: float

    @property
    def clear_minimum_at_zero(self) -> bool:
        """The minimum within :data:`CLEAR_BASIN_MAX_OFFSET_PX` of 0 and a depth of at least
        :data:`CLEAR_BASIN_MIN_DEPTH`."""
        return (
            abs(self.argmin_x_px) <= CLEAR_BASIN_MAX_OFFSET_PX
            and self.depth >= CLEAR_BASIN_MIN_DEPTH
        )

    def to_dict(self) -> dict[str, object]:
        return {
            "loss": self.loss,
            "argmin_x_px": self.argmin_x_px,
            "argmin_xy_px": list(self.argmin_xy_px),
            "depth": self.depth,
            "basin_width_px": self.basin_width_px,
            "basin_open": self.basin_open,
            "value_at_zero": self.value_at_zero,
            "value_range": self.value_range,
            "clear_minimum_at_zero": self.clear_minimum_at_zero,
        }


# -- landscapes ----------------------------------------------------------------------------------
def _shift_rows(image: torch.Tensor, dy: float) -> torch.Tensor:
    """``out(x, y) = image(x, y + dy)`` (bilinear, border repeated)."""
    if dy == 0:
        return image
    offset = torch.full_like(image[:, :1].transpose(-1, -2), float(dy))
    return sample_at_offset(image.transpose(-1, -2), offset, padding_mode="border")[0].transpose(
        -1, -2
    )


def landscape_mask(
    disparity_left: torch.Tensor,
    grid: ShiftGrid,
    disparity_right: torch.Tensor | None = None,
    *,
    threshold_px: float = 2.0,
) -> torch.Tensor:
    """The pixels ``M`` a landscape averages over (module docstring).

    Args:
        disparity_left: ``(1, 1, H, W)`` reference ``D^l``, pixels, NaN unknown.
        grid: the shifts.
        disparity_right: ``(1, 1, H, W)`` reference ``D^r`` or None (no left-right check).
        threshold_px: the left-right check's threshold ``t``.

    Returns:
        ``(1, 1, H, W)`` bool.
    """
    _, _, H, W = disparity_left.shape
    known = torch.isfinite(disparity_left)
    d = torch.where(known, disparity_left, torch.zeros_like(disparity_left))
    xs = torch.arange(W, dtype=d.dtype).view(1, 1, 1, W)
    ys = torch.arange(H, dtype=d.dtype).view(1, 1, H, 1)
    x_min, x_max = grid.x_px.min(), grid.x_px.max()
    y_min, y_max = grid.y_px.min(), grid.y_px.max()
    inside_x = (xs - d - x_max >= 0) & (xs - d - x_min <= W - 1)
    inside_y = (ys + y_min >= 0) & (ys + y_max <= H - 1)
    mask = known & inside_x & inside_y
    if disparity_right is not None:
        right = torch.nan_to_num(disparity_right, nan=-1e6)
        mask &= occlusion_mask(d, right, threshold_px)[0]
    return mask


def compute_landscapes(
    left: torch.Tensor,
    right: torch.Tensor,
    disparity_left: torch.Tensor,
    disparity_right: torch.Tensor | None = None,
    *,
    losses: Sequence[str] = LOSSES,
    grid: ShiftGrid | None = None,
    settings: CostSettings | None = None,
    threshold_px: float = 2.0,
    chunk: int = 16,
    progress=None,
) -> dict[str, Landscape]:
    """Every loss in ``losses`` over the shifts of ``grid`` (module docstring).

    Args:
        left: ``(1, C, H, W)`` intensity image in [0, 1].
        right: ``(1, C', H, W)`` right-view modality on the right grid.
        disparity_left: ``(1, 1, H, W)`` reference ``D^l``, pixels, NaN unknown (filled along
            rows for the warp, left out of ``M``).
        disparity_right: ``(1, 1, H, W)`` reference ``D^r`` for the occlusion mask, or None.
        losses: names from :data:`LOSSES`.
        grid: the shifts (default :class:`ShiftGrid`).
        settings: windows and scales of the errors (default :class:`CostSettings`: the
            recipe's scales ``(1, 2, 4)``, the losses' SSIM window).
        threshold_px: the left-right check's threshold.
        chunk: shifts evaluated in one batch.
        progress: called with no argument after each row ``dy`` (a progress bar's advance;
            :func:`rows_to_compute` rows in all).

    Returns:
        loss name -> :class:`Landscape`.

    Raises:
        ShapeError: tensors that are not single ``(1, C, H, W)`` images on one grid.
        ConfigError: an unknown loss, or no pixel left in ``M``.
    """
    grid = grid or ShiftGrid()
    for name, t in (("left", left), ("right", right), ("disparity_left", disparity_left)):
        if not isinstance(t, torch.Tensor) or t.ndim != 4 or t.shape[0] != 1:
            shape = tuple(t.shape) if isinstance(t, torch.Tensor) else type(t).__name__
            raise ShapeError(f"{name} must be a (1, C, H, W) tensor, got {shape}")
        if t.shape[-2:] != left.shape[-2:]:
            raise ShapeError(
                f"{name} is {tuple(t.shape[-2:])} but left is {tuple(left.shape[-2:])}: one grid"
            )
    unknown = [loss for loss in losses if loss not in LOSSES]
    if unknown:
        raise ConfigError(f"unknown losses {unknown}; known: {list(LOSSES)}")
    left = left.float().mean(dim=1, keepdim=True)
    right = right.float().mean(dim=1, keepdim=True)
    d_right = None if disparity_right is None else disparity_right.float()
    mask = landscape_mask(disparity_left.float(), grid, d_right, threshold_px=threshold_px)
    if not bool(mask.any()):
        raise ConfigError(
            "no pixel has a known reference disparity whose match stays inside the right image "
            f"at every shift up to {grid.max_x_px} px: use a smaller --max-shift-px"
        )
    from evstereo.eval.sgbm import fill_invalid_horizontal

    filled = fill_invalid_horizontal(disparity_left[0, 0].float().cpu().numpy())
    base = torch.from_numpy(filled)[None, None].to(left.device)
    settings = settings or CostSettings()
    # every shift to evaluate: the curve's row, then the heat map's other rows
    jobs = [(0.0, grid.x_px)] + [(float(dy), grid.heat_x_px) for dy in grid.y_px if dy != 0]
    results: dict[str, dict[float, np.ndarray]] = {loss: {} for loss in losses}
    with torch.no_grad():
        for dy, xs in jobs:
            shifted = _shift_rows(right, dy)
            row = {loss: np.empty(len(xs)) for loss in losses}
            for start in range(0, len(xs), chunk):
                dx = torch.tensor(xs[start : start + chunk], dtype=left.dtype).view(-1, 1, 1, 1)
                disparity = base + dx  # (n, 1, H, W)
                for loss in losses:
                    v = loss_values(loss, left, shifted, disparity, mask, settings)
                    row[loss][start : start + len(dx)] = v.double().cpu().numpy()
            for loss in losses:
                results[loss][dy] = row[loss]
            if progress is not None:
                progress()
    pixels = int(mask.sum())
    x, heat_x, ys = grid.x_px, grid.heat_x_px, grid.y_px
    on_curve = np.searchsorted(x, heat_x)
    out = {}
    for loss in losses:
        curve = results[loss][0.0]
        heat = np.stack([curve[on_curve] if dy == 0 else results[loss][float(dy)] for dy in ys])
        out[loss] = Landscape(loss, x, curve, heat_x, ys, heat, pixels)
    return out


def rows_to_compute(grid: ShiftGrid) -> int:
    """How many rows ``dy`` :func:`compute_landscapes` evaluates (for a progress bar's total)."""
    return len(grid.y_px)


# -- summaries -------------------------------------------------------------------------------------
def _value_at(x: np.ndarray, curve: np.ndarray, at: float) -> float:
    return float(np.interp(at, x, curve))


def _crest(curve: np.ndarray, start: int, step: int, tol: float) -> tuple[int, bool]:
    """Index of the crest walking from ``start`` by ``step``, and whether the walk hit the end."""
    best, best_i, i = curve[start], start, start
    while 0 <= i + step < len(curve):
        i += step
        if curve[i] > best:
            best, best_i = curve[i], i
        elif curve[i] < best - tol:
            return best_i, False
    return best_i, True


def summarize(
    landscape: Landscape,
    *,
    depth_offset_px: float = 2.0,
    tolerance: float = 0.05,
    basin_step_px: float = 1.0,
) -> LandscapeSummary:
    """Minimum, depth and basin of a landscape's curve (:class:`LandscapeSummary`).

    Raises:
        ConfigError: the depth offset lies outside the grid's horizontal range.
    """
    x, curve = landscape.x_px, landscape.curve
    if depth_offset_px > x.max():
        raise ConfigError(
            f"the depth offset {depth_offset_px} px is outside the shifts (up to {x.max()} px)"
        )
    i = int(np.argmin(curve))
    argmin = float(x[i])
    if 0 < i < len(curve) - 1:
        a, b, c = curve[i - 1], curve[i], curve[i + 1]
        denominator = a - 2 * b + c
        if denominator > 0:
            step = float(x[i + 1] - x[i])
            argmin += float(np.clip(0.5 * (a - c) / denominator, -0.5, 0.5)) * step
    span = float(curve.max() - curve.min())
    at_zero = _value_at(x, curve, 0.0)
    sides = min(_value_at(x, curve, -depth_offset_px), _value_at(x, curve, depth_offset_px))
    depth = (sides - at_zero) / sides if sides > 0 else 0.0
    stride = max(1, round(basin_step_px / float(x[1] - x[0])))
    left_i, left_open = _crest(curve, i, -stride, tolerance * span)
    right_i, right_open = _crest(curve, i, +stride, tolerance * span)
    row, col = np.unravel_index(int(np.argmin(landscape.heat)), landscape.heat.shape)
    return LandscapeSummary(
        loss=landscape.loss,
        argmin_x_px=round(argmin, 4),
        argmin_xy_px=(float(landscape.heat_x_px[col]), float(landscape.y_px[row])),
        depth=round(float(depth), 4),
        basin_width_px=float(x[right_i] - x[left_i]),
        basin_open=bool(left_open or right_open),
        value_at_zero=at_zero,
        value_range=span,
    )


def claim_verdict(summaries: Mapping[str, LandscapeSummary]) -> str:
    """The paper's claim checked on one right input: "only SSIM on gradients has its minimum at
    the true alignment with a clear basin" (:attr:`LandscapeSummary.clear_minimum_at_zero`).

    Returns:
        ``"agrees"`` (``ssim_grad`` clear, none of ``l1``, ``l1_grad``, ``ssim``),
        ``"partly"`` (``ssim_grad`` clear, and some of the others too) or ``"disagrees"``
        (``ssim_grad`` not clear).

    Raises:
        ConfigError: a loss of :data:`PAPER_LOSSES` is missing.
    """
    missing = [loss for loss in PAPER_LOSSES if loss not in summaries]
    if missing:
        raise ConfigError(f"the claim needs the losses {missing} too")
    if not summaries["ssim_grad"].clear_minimum_at_zero:
        return "disagrees"
    others = [loss for loss in PAPER_LOSSES[:3] if summaries[loss].clear_minimum_at_zero]
    return "partly" if others else "agrees"


def study_record(landscapes: Mapping[str, Mapping[str, Landscape]]) -> dict[str, object]:
    """The JSON-ready record of a study: right input -> its losses' summaries (with the curve
    and the heat map) and its claim verdict (when the paper's losses are all there)."""
    record: dict[str, object] = {}
    for name, maps in landscapes.items():
        summaries = {loss: summarize(land) for loss, land in maps.items()}
        losses = {}
        for loss, land in maps.items():
            losses[loss] = {
                **summaries[loss].to_dict(),
                "pixels": land.pixels,
                "curve": [round(float(v), 6) for v in land.curve],
                "heat": [[round(float(v), 6) for v in row] for row in land.heat],
            }
        entry: dict[str, object] = {"losses": losses}
        if all(loss in summaries for loss in PAPER_LOSSES):
            entry["paper_claim"] = claim_verdict(summaries)
        record[name] = entry
    return record
