"""The non-learned reconstructor: a per-pixel high-pass filter of the event stream.

After Scheerlinck, Barnes and Mahony, "Continuous-time intensity estimation using event cameras"
(ACCV 2018), the high-pass filter without frames. Each pixel holds a log-intensity state
``L`` that decays toward 0 with the cut-off ``alpha`` (rad/s) between its events and jumps by
``c * p`` at each event of polarity ``p``:

    L(t) = exp(-alpha (t - t_j)) L(t_j)            between events,
    L(t_j+) = L(t_j-) + c p_j                      at event j.

The filter is linear and time-invariant, so the state at the end ``T`` of a window is exactly

    L(T) = exp(-alpha (T - T0)) L(T0) + sum_j c p_j exp(-alpha (T - t_j)),

a sum over the window's events that one weighted ``np.bincount`` per window computes for all
pixels at once (no per-pixel time bookkeeping and no ``np.add.at`` is needed: the exponential
weight of each event already carries its own decay). The image is the state on a symmetric
log scale: ``0.5 + 0.5 * L / r`` clipped to [0, 1], with ``r`` the ``output_quantile`` of
``|L|`` over the image (at least ``contrast``), so a pixel without events decays to mid gray,
ON events brighten and OFF events darken.

:meth:`FilterReconstructor.reconstruct` filters the events themselves (exact).
:meth:`FilterReconstructor.step` takes a voxel grid instead: an un-normalised voxel grid holds
each event split between the two bins nearest in time, and bin ``b`` stands for the time
``T0 + b (T - T0) / (B - 1)``, so the same formula with the bins as events is exact up to that
bilinear split in time.

Glossary: ``N`` batch, ``B`` time bins, ``H``, ``W`` rows and columns, ``E`` events.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import torch
from torch import Tensor

from evstereo.errors import ConfigError, EventsError, ShapeError
from evstereo.recon.base import Reconstructor, _check_times, _windows

if TYPE_CHECKING:
    from evstereo.events import Events


@dataclass(frozen=True)
class FilterConfig:
    """The high-pass filter's parameters.

    Attributes:
        arch: always ``"filter"``.
        contrast: log-intensity jump per event ``c`` (the sensor's contrast threshold).
        cutoff_rad_s: the filter's cut-off frequency ``alpha`` in rad/s; the state of a pixel
            without events halves in ``ln 2 / alpha`` seconds (0.14 s at 5 rad/s).
        output_quantile: the quantile of ``|L|`` over an image that maps to black and white.
        voxel_window_us: the window length that :meth:`FilterReconstructor.step` assumes when
            it is not told one.
    """

    arch: Literal["filter"] = "filter"
    contrast: float = 0.2
    cutoff_rad_s: float = 5.0
    output_quantile: float = 0.99
    voxel_window_us: float = 50_000.0

    def __post_init__(self) -> None:
        if not self.contrast > 0:
            raise ConfigError(f"filter.contrast must be positive, got {self.contrast}")
        if not self.cutoff_rad_s >= 0:
            raise ConfigError(f"filter.cutoff_rad_s must be >= 0, got {self.cutoff_rad_s}")
        if not 0 < self.output_quantile <= 1:
            raise ConfigError(
                f"filter.output_quantile must be in (0, 1], got {self.output_quantile}"
            )
        if not self.voxel_window_us > 0:
            raise ConfigError(
                f"filter.voxel_window_us must be positive, got {self.voxel_window_us}"
            )


def integrate_events(
    state: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    t_us: np.ndarray,
    p: np.ndarray,
    *,
    t_state_us: int,
    t_end_us: int,
    contrast: float,
    cutoff_rad_s: float,
) -> np.ndarray:
    """Advance the filter's log-intensity state from ``t_state_us`` to ``t_end_us`` (exact).

    Args:
        state: ``(H, W)`` float64 log-intensity state at ``t_state_us``; not modified.
        x, y: ``(E,)`` integer pixel coordinates of the events.
        t_us: ``(E,)`` event times in microseconds, within ``[t_state_us, t_end_us]``.
        p: ``(E,)`` polarities in {-1, +1}.
        t_state_us: the time of ``state``.
        t_end_us: the time of the returned state.
        contrast: log-intensity jump per event.
        cutoff_rad_s: decay rate in rad/s.

    Returns:
        ``(H, W)`` float64 state at ``t_end_us``.

    Raises:
        EventsError: ``t_end_us < t_state_us`` or an event outside that interval.

    Examples:
        >>> s = integrate_events(np.zeros((1, 2)), np.array([1]), np.array([0]),
        ...     np.array([0]), np.array([1]), t_state_us=0, t_end_us=0,
        ...     contrast=0.2, cutoff_rad_s=5.0)
        >>> s.round(3).tolist()
        [[0.0, 0.2]]
    """
    height, width = state.shape
    if t_end_us < t_state_us:
        raise EventsError(f"filter end time {t_end_us} us is before its state's {t_state_us} us")
    alpha_per_us = cutoff_rad_s * 1e-6
    out = state * np.exp(-alpha_per_us * (t_end_us - t_state_us))
    if len(t_us) == 0:
        return out
    t_us = np.asarray(t_us, dtype=np.int64)
    if t_us.min() < t_state_us or t_us.max() > t_end_us:
        raise EventsError(
            f"filter events must lie in [{t_state_us}, {t_end_us}] us, got "
            f"[{t_us.min()}, {t_us.max()}] us"
        )
    weights = contrast * np.asarray(p, dtype=np.float64) * np.exp(-alpha_per_us * (t_end_us - t_us))
    index = np.asarray(y, dtype=np.int64) * width + np.asarray(x, dtype=np.int64)
    return out + np.bincount(index, weights=weights, minlength=height * width).reshape(
        height, width
    )


def integrate_voxel(
    state: np.ndarray,
    voxel: np.ndarray,
    *,
    duration_us: float,
    contrast: float,
    cutoff_rad_s: float,
) -> np.ndarray:
    """Advance the state over one window given its un-normalised voxel grid.

    Bin ``b`` of ``B`` stands for the time ``b / (B - 1)`` of the way through the window (the
    window's end for ``B = 1``), E2VID's bilinear time axis.

    Args:
        state: ``(N, H, W)`` float64 state at the window's start; not modified.
        voxel: ``(N, B, H, W)`` signed event counts per bin (not normalised).
        duration_us: the window's length in microseconds.
        contrast: log-intensity jump per event.
        cutoff_rad_s: decay rate in rad/s.

    Returns:
        ``(N, H, W)`` float64 state at the window's end.
    """
    bins = voxel.shape[1]
    alpha_per_us = cutoff_rad_s * 1e-6
    if bins > 1:
        age_us = duration_us * (bins - 1 - np.arange(bins)) / (bins - 1)  # (B,)
    else:
        age_us = np.zeros(1)
    weights = contrast * np.exp(-alpha_per_us * age_us)  # (B,)
    jumps = np.tensordot(voxel.astype(np.float64), weights, axes=([1], [0]))  # (N, H, W)
    return state * np.exp(-alpha_per_us * duration_us) + jumps


def state_to_image(state: np.ndarray, *, quantile: float, min_range: float) -> np.ndarray:
    """Map log-intensity states to images on a symmetric scale around mid gray.

    Args:
        state: ``(..., H, W)`` log-intensity states.
        quantile: the quantile of ``|state|`` over each image that maps to 0 and 1.
        min_range: the smallest range (so an image without events stays mid gray).

    Returns:
        ``(..., H, W)`` float32 in [0, 1]: ``0.5 + 0.5 * state / r``, clipped.

    Examples:
        >>> state_to_image(np.array([[-1.0, 0.0, 1.0]]), quantile=1.0, min_range=0.2).tolist()
        [[0.0, 0.5, 1.0]]
    """
    magnitude = np.abs(state).reshape(*state.shape[:-2], -1)
    scale = np.maximum(np.quantile(magnitude, quantile, axis=-1), min_range)
    image = 0.5 + 0.5 * state / scale[..., None, None]
    return np.clip(image, 0.0, 1.0).astype(np.float32)


class FilterReconstructor(Reconstructor):
    """The high-pass filter as a streaming reconstructor (no weights, no torch model).

    Args:
        config: the filter's parameters.

    Examples:
        >>> rec = FilterReconstructor(FilterConfig())
        >>> tuple(rec.step(torch.zeros(5, 4, 6)).shape)
        (1, 1, 4, 6)
    """

    name = "filter"
    num_bins = 5

    def __init__(self, config: FilterConfig | None = None) -> None:
        self.config = config or FilterConfig()
        self._state: np.ndarray | None = None  # (N, H, W) float64

    def reset(self) -> None:
        self._state = None

    def step(self, voxel: Tensor, *, duration_us: float | None = None) -> Tensor:
        """Feed an un-normalised voxel grid (signed event counts) of any number of bins.

        Args:
            voxel: ``(N, B, H, W)`` or ``(B, H, W)`` float tensor.
            duration_us: the window's length; defaults to ``config.voxel_window_us``.

        Returns:
            ``(N, 1, H, W)`` float32 tensor in [0, 1].
        """
        if not isinstance(voxel, Tensor) or not voxel.is_floating_point():
            raise ShapeError(
                f"voxel must be a floating-point torch.Tensor, got {type(voxel).__name__}"
            )
        if voxel.ndim == 3:
            voxel = voxel.unsqueeze(0)
        if voxel.ndim != 4:
            raise ShapeError(
                f"voxel must have shape (N, B, H, W) or (B, H, W), got {tuple(voxel.shape)}"
            )
        duration = self.config.voxel_window_us if duration_us is None else float(duration_us)
        array = voxel.detach().cpu().numpy()
        n, _, height, width = array.shape
        state = self._state
        if state is None:
            state = np.zeros((n, height, width))
        elif state.shape != (n, height, width):
            raise ShapeError(
                f"this stream's state is for (N, H, W) = {state.shape}, got a voxel of shape "
                f"{tuple(voxel.shape)}; call reset() before changing the size"
            )
        self._state = integrate_voxel(
            state,
            array,
            duration_us=duration,
            contrast=self.config.contrast,
            cutoff_rad_s=self.config.cutoff_rad_s,
        )
        image = self._image(self._state)
        return torch.from_numpy(image[:, None]).to(voxel.device)

    def reconstruct(
        self,
        events: Events,
        times_us: Sequence[int] | np.ndarray,
        *,
        num_bins: int | None = None,
        window_us: int | None = None,
    ) -> np.ndarray:
        """Filter the events themselves (exact) and return the image at each requested time.

        The state runs over the whole stream from zero. With ``window_us``, only the events
        of ``[times_us[k] - window_us, times_us[k])`` are added (each event once, where
        windows overlap); the decay goes on across gaps. ``num_bins`` is ignored: no voxel
        grid is built.

        Args:
            events: the stream (one sensor).
            times_us: ``(T,)`` non-decreasing times in microseconds.
            num_bins: ignored.
            window_us: a fixed window length in microseconds, or None for all events.

        Returns:
            ``(T, H, W)`` float32 images in [0, 1].
        """
        times = _check_times(times_us, window_us)
        self.reset()
        out = np.empty((len(times), events.height, events.width), dtype=np.float32)
        state = np.zeros((events.height, events.width))
        t_state: int | None = None
        for k, (t0, t1) in enumerate(_windows(events, times, window_us)):
            if t_state is None:
                t_state = t0
            window = events.window(max(t0, t_state), t1)
            state = integrate_events(
                state,
                window.x,
                window.y,
                window.t,
                window.p,
                t_state_us=t_state,
                t_end_us=t1,
                contrast=self.config.contrast,
                cutoff_rad_s=self.config.cutoff_rad_s,
            )
            t_state = t1
            out[k] = self._image(state)
        self._state = state[None]
        return out

    def _image(self, state: np.ndarray) -> np.ndarray:
        return state_to_image(
            state, quantile=self.config.output_quantile, min_range=self.config.contrast
        )

    def __repr__(self) -> str:
        return f"FilterReconstructor({self.config})"
