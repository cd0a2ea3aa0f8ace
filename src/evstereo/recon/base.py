"""The one interface of every event-to-image reconstructor.

Two levels:

- :class:`ReconNet` is the learned ``nn.Module``. Its ``forward(voxel, state)`` is pure: it
  returns ``ReconOutput(image, state)`` and keeps nothing between calls, so training code can
  run truncated back-propagation through time by passing the state along itself.
- :class:`Reconstructor` is the streaming device that users call: it holds the recurrent state
  of one event stream (``reset()``, ``step(voxel)``) and turns a whole stream into images at
  requested times (``reconstruct``). :class:`NetReconstructor` wraps a :class:`ReconNet`;
  the non-learned filter (:mod:`evstereo.recon.filter`) implements the same interface.

Glossary: ``N`` batch, ``B`` time bins, ``H``, ``W`` rows and columns, ``T`` requested times.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import torch
from torch import Tensor, nn

from evstereo.errors import ConfigError, EventsError, ShapeError

if TYPE_CHECKING:
    from evstereo.events import Events

RecurrentState = tuple[Any, ...] | None
"""The recurrent state of a net: one entry per recurrent layer (a tensor for a ConvGRU, a
``(hidden, cell)`` pair for a ConvLSTM), or None at the start of a stream."""


class ReconOutput(NamedTuple):
    """What :meth:`ReconNet.forward` returns.

    Attributes:
        image: ``(N, 1, H, W)`` float32 in [0, 1].
        state: the recurrent state to pass to the next call.
    """

    image: Tensor
    state: RecurrentState


def check_voxel(voxel: Tensor, num_bins: int, *, where: str = "voxel") -> Tensor:
    """Check a voxel grid tensor and return it as ``(N, B, H, W)``.

    Args:
        voxel: ``(N, B, H, W)`` or ``(B, H, W)`` floating-point tensor.
        num_bins: the ``B`` the model expects.

    Raises:
        ShapeError: not a floating tensor, wrong number of dimensions, or ``B != num_bins``.
    """
    if not isinstance(voxel, Tensor):
        raise ShapeError(
            f"{where} must be a torch.Tensor of shape (N, B, H, W) or (B, H, W), "
            f"got {type(voxel).__name__}"
        )
    if not voxel.is_floating_point():
        raise ShapeError(f"{where} must be a floating-point tensor, got dtype {voxel.dtype}")
    if voxel.ndim == 3:
        voxel = voxel.unsqueeze(0)
    if voxel.ndim != 4:
        raise ShapeError(
            f"{where} must have shape (N, B, H, W) or (B, H, W), got {tuple(voxel.shape)}"
        )
    if voxel.shape[1] != num_bins:
        raise ShapeError(
            f"{where} has {voxel.shape[1]} time bins (shape {tuple(voxel.shape)}); this model "
            f"was built for num_bins={num_bins}"
        )
    return voxel


class ReconNet(nn.Module, abc.ABC):
    """A learned reconstruction net: ``forward(voxel, state) -> ReconOutput``.

    Subclasses set ``config`` (their frozen config dataclass) and ``num_bins``.
    """

    config: Any
    num_bins: int

    @abc.abstractmethod
    def forward(self, voxel: Tensor, state: RecurrentState = None) -> ReconOutput:
        """One recurrent step.

        Args:
            voxel: ``(N, B, H, W)`` float32 voxel grid, ``B = num_bins``.
            state: the state returned by the previous call, or None at the start of a stream.

        Returns:
            ``ReconOutput(image (N, 1, H, W) in [0, 1], new_state)``.
        """

    def num_parameters(self) -> int:
        """The number of trainable parameters."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)


PRECISIONS: dict[str, torch.dtype] = {"float32": torch.float32, "bfloat16": torch.bfloat16}
"""The precisions a learned reconstructor runs in (:class:`NetReconstructor`)."""


class Reconstructor(abc.ABC):
    """A streaming event-to-image reconstructor that holds one stream's state.

    Attributes:
        name: the registry name (``"e2vid"``, ``"firenet"``, ``"filter"``).
        config: the frozen config dataclass it was built from.
        num_bins: time bins of the voxel grids that :meth:`step` takes.
    """

    name: str
    config: Any
    num_bins: int

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget the stream: the next :meth:`step` starts from the initial state."""

    @abc.abstractmethod
    def step(self, voxel: Tensor, *, duration_us: float | None = None) -> Tensor:
        """Feed the voxel grid of the next window; return the image at the window's end.

        Args:
            voxel: ``(N, B, H, W)`` or ``(B, H, W)`` float32 voxel grid.
            duration_us: the window's length in microseconds. The nets ignore it; the filter
                uses it to decay its state (it falls back to its config's
                ``voxel_window_us``).

        Returns:
            ``(N, 1, H, W)`` float32 tensor in [0, 1]. The state is kept for the next step.

        Raises:
            ShapeError: a voxel of the wrong shape, or a size that differs from the state's.
        """

    def reconstruct(
        self,
        events: Events,
        times_us: Sequence[int] | np.ndarray,
        *,
        num_bins: int | None = None,
        window_us: int | None = None,
    ) -> np.ndarray:
        """Run over an event stream from the initial state; the image at each requested time.

        The ``k``-th image sees the voxel grid of the events with
        ``t0 <= t < times_us[k]``, where ``t0`` is ``times_us[k - 1]`` (the stream's first event
        time for ``k = 0``) or, when ``window_us`` is given, ``times_us[k] - window_us``. The
        voxel's time axis spans ``[t0, times_us[k]]``, and it is normalised (E2VID's
        convention). An empty window gives a zero voxel, and the state still advances.

        Args:
            events: the stream (one sensor).
            times_us: ``(T,)`` non-decreasing times in microseconds.
            num_bins: voxel bins; None uses the model's (``self.num_bins``).
            window_us: a fixed window length in microseconds, or None for the spans between
                consecutive requested times.

        Returns:
            ``(T, H, W)`` float32 images in [0, 1].

        Raises:
            EventsError: times that are not one-dimensional and non-decreasing, or a
                non-positive ``window_us``.
            ShapeError: ``num_bins`` differs from the model's.
        """
        times = _check_times(times_us, window_us)
        if num_bins is not None and num_bins != self.num_bins:
            raise ShapeError(
                f"num_bins={num_bins} was asked, but this {self.name} model takes voxel grids "
                f"of {self.num_bins} bins"
            )
        self.reset()
        out = np.empty((len(times), events.height, events.width), dtype=np.float32)
        for k, (t0, t1) in enumerate(_windows(events, times, window_us)):
            voxel = self.voxel_for(events.window(t0, t1), t0, t1)
            out[k] = self.step(voxel, duration_us=float(t1 - t0))[0, 0].cpu().numpy()
        return out

    def run_windows(self, voxels: Tensor, *, duration_us: float | None = None) -> Tensor:
        """From the initial state, step through consecutive windows; the image after the last.

        This is how a stereo front end reconstructs one frame with history: the ``K - 1``
        windows before the frame's own window warm the recurrent state up, and the state is
        forgotten again afterwards (so calls do not leak into each other).

        Args:
            voxels: ``(N, K, B, H, W)`` float32, ``K >= 1`` windows of equal length, oldest
                first; the last is the frame's own window.
            duration_us: each window's length in microseconds (see :meth:`step`).

        Returns:
            ``(N, 1, H, W)`` float32 tensor in [0, 1].

        Raises:
            ShapeError: ``voxels`` is not five-dimensional with ``K >= 1``, or has the wrong
                number of bins.
        """
        if voxels.ndim != 5 or voxels.shape[1] < 1:
            raise ShapeError(
                f"voxels must be (N, K, {self.num_bins}, H, W) with K >= 1, "
                f"got {tuple(voxels.shape)}"
            )
        self.reset()
        try:
            with torch.no_grad():
                for k in range(voxels.shape[1]):
                    image = self.step(voxels[:, k], duration_us=duration_us)
        finally:
            self.reset()
        return image

    def voxel_for(self, window: Events, t_start_us: int, t_end_us: int) -> Tensor:
        """The ``(B, H, W)`` float32 voxel grid this reconstructor takes for one window.

        Training data must be built the same way: ``to_voxel_grid(window, B, normalize=True,
        t_start_us=t_start_us, t_end_us=t_end_us)``; an empty window gives zeros.
        """
        if len(window) == 0 or t_end_us <= t_start_us:
            return torch.zeros(self.num_bins, window.height, window.width)
        from evstereo.events import to_voxel_grid  # lazy: the representations module

        voxel = to_voxel_grid(
            window, self.num_bins, normalize=True, t_start_us=t_start_us, t_end_us=t_end_us
        )
        return torch.as_tensor(np.asarray(voxel, dtype=np.float32))


class NetReconstructor(Reconstructor):
    """The streaming wrapper of a learned :class:`ReconNet` (inference, no gradients).

    Args:
        name: registry name.
        net: the module; it is put in eval mode.
        device: where to run; voxels are moved there.
        precision: ``"float32"`` (the default), or ``"bfloat16"``: weights, activations and
            the recurrent state in bfloat16, channels-last (on a CPU with AVX-512 BF16 or AMX,
            oneDNN runs such convolutions several times faster; the images returned are still
            float32). Bfloat16 keeps 8 bits of mantissa: the images differ slightly from the
            float32 ones (``tests/recon/test_recon_precision.py`` bounds the difference;
            docs/results.md compares the SSIM of both).

    Raises:
        ConfigError: an unknown ``precision``.
    """

    def __init__(
        self,
        name: str,
        net: ReconNet,
        *,
        device: str | torch.device = "cpu",
        precision: str = "float32",
    ) -> None:
        if precision not in PRECISIONS:
            raise ConfigError(f"unknown precision {precision!r}; known: {', '.join(PRECISIONS)}")
        self.name = name
        self.precision = precision
        self._dtype = PRECISIONS[precision]
        self._memory_format = (
            torch.channels_last if precision == "bfloat16" else torch.contiguous_format
        )
        self.net = net.to(device, self._dtype).to(memory_format=self._memory_format).eval()
        self.config = net.config
        self.num_bins = net.num_bins
        self.device = torch.device(device)
        self._state: RecurrentState = None
        self._size: tuple[int, int, int] | None = None

    def reset(self) -> None:
        self._state = None
        self._size = None

    def step(self, voxel: Tensor, *, duration_us: float | None = None) -> Tensor:
        voxel = check_voxel(voxel, self.num_bins).to(self.device, self._dtype)
        voxel = voxel.contiguous(memory_format=self._memory_format)
        size = (voxel.shape[0], voxel.shape[2], voxel.shape[3])
        if self._size is not None and size != self._size:
            raise ShapeError(
                f"this stream's state is for (N, H, W) = {self._size}, got a voxel of shape "
                f"{tuple(voxel.shape)}; call reset() before changing the size"
            )
        with torch.no_grad():
            image, self._state = self.net(voxel, self._state)
        self._size = size
        return image.float().contiguous()

    def __repr__(self) -> str:
        return f"NetReconstructor({self.name!r}, {self.net.num_parameters()} parameters)"


def _check_times(times_us: Sequence[int] | np.ndarray, window_us: int | None) -> np.ndarray:
    times = np.asarray(times_us)
    if times.ndim != 1 or times.size == 0:
        raise EventsError(f"times_us must be a non-empty 1-D sequence, got shape {times.shape}")
    if times.dtype.kind not in "iu":
        if times.dtype.kind != "f" or not np.all(np.isfinite(times)):
            raise EventsError(f"times_us must be integer microseconds, got dtype {times.dtype}")
    times = times.astype(np.int64)
    if np.any(np.diff(times) < 0):
        raise EventsError("times_us must be non-decreasing")
    if window_us is not None and window_us <= 0:
        raise EventsError(f"window_us must be positive, got {window_us}")
    return times


def _windows(events: Events, times: np.ndarray, window_us: int | None) -> list[tuple[int, int]]:
    """``(t0, t1)`` of each requested time (see :meth:`Reconstructor.reconstruct`)."""
    if window_us is not None:
        return [(int(t) - int(window_us), int(t)) for t in times]
    first = min(int(events.t[0]), int(times[0])) if len(events) else int(times[0])
    starts = np.concatenate([[first], times[:-1]])
    return [(int(a), int(b)) for a, b in zip(starts, times, strict=True)]


def check_positive_fields(config: object, names: tuple[str, ...]) -> None:
    """Raise ConfigError unless each named field of ``config`` is > 0."""
    for name in names:
        value = getattr(config, name)
        if value <= 0:
            raise ConfigError(f"{config.arch}.{name} must be positive, got {value}")


def check_odd_fields(config: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(config, name)
        if value <= 0 or value % 2 == 0:
            raise ConfigError(f"{config.arch}.{name} must be a positive odd number, got {value}")
