"""The front end of one model, :class:`RightInput`: the only code that turns voxel grids (with
their history windows) or event streams into the stereo net's right tensor."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from evstereo.data.synthetic import HISTORY_KEY
from evstereo.errors import ConfigError, EmptyWindowError, ShapeError
from evstereo.events import voxel_windows
from evstereo.images import to_gray
from evstereo.inputs.model_inputs import InputsConfig, ModelInputs, right_key
from evstereo.recon import build as build_reconstructor

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.recon import Reconstructor


def event_windows(
    events: Events,
    *,
    num_bins: int,
    window_ms: float,
    history: int = 0,
    t_end_us: int | None = None,
) -> tuple[torch.Tensor, float]:
    """The ``(K + 1, B, H, W)`` float32 voxel grids of the window ``[t_end - window, t_end)``
    and of the ``K = history`` windows of the same length before it (oldest first; empty ones
    are zeros), with the window length in microseconds.

    Args:
        events: the right sensor's events.
        num_bins: voxel bins ``B``.
        window_ms: the window's length, milliseconds.
        history: earlier windows ``K``.
        t_end_us: the window's end (exclusive), microseconds; default just after the last event.

    Raises:
        ConfigError: a window that is not positive.
        EmptyWindowError: no event in the last window.
    """
    t_end, window_us = checked_window(events, window_ms=window_ms, t_end_us=t_end_us)
    grids = voxel_windows(events, t_end, window_us, int(history) + 1, int(num_bins))
    return torch.from_numpy(grids), float(window_us)


def checked_window(
    events: Events, *, window_ms: float, t_end_us: int | None = None
) -> tuple[int, int]:
    """``(t_end, window_us)`` of the window ``[t_end - window, t_end)`` a matcher reads, in
    microseconds; ``t_end`` defaults to just after the last event.

    Raises:
        ConfigError: a window that is not positive.
        EmptyWindowError: no event in the window.
    """
    window_us = round(float(window_ms) * 1e3)
    if window_us <= 0:
        raise ConfigError(f"window_ms must be > 0, got {window_ms}")
    if t_end_us is None:
        if len(events) == 0:
            raise EmptyWindowError("the event stream is empty; there is nothing to match")
        t_end_us = int(events.t[-1]) + 1
    t_end = int(t_end_us)
    if len(events.window(t_end - window_us, t_end)) == 0:
        raise EmptyWindowError(
            f"no events in the window [{t_end - window_us}, {t_end}) us; the stream spans "
            f"[{int(events.t[0]) if len(events) else 0}, "
            f"{int(events.t[-1]) if len(events) else 0}] us (set --t-end-us / --window-ms)"
        )
    return t_end, window_us


class RightInput:
    """The front end of one model: a batch, voxel grids or events -> its ``(left, right)``
    inputs on a device.

    ``gray`` and ``voxel`` pass the sample's tensor through; ``recon`` runs the reconstructor
    from its initial state through the ``inputs.recon_history`` windows before each frame's
    and then the frame's own. A frozen reconstructor runs without gradients; a trainable one
    (:attr:`trainable`, training with ``data.recon_trainable``) runs with them while gradients
    are enabled, so the losses reach its weights through every window.

    Args:
        inputs: what the model takes.
        device: where the inputs go (and the reconstructor runs).
        reconstructor: the reconstructor of a ``recon`` input (built from ``inputs`` with
            :func:`evstereo.recon.build` when None).
        trainable: fine-tune the learned reconstructor (its net is :attr:`trainable`).
        precision: the precision of a reconstructor built here (``float32`` or ``bfloat16``;
            :class:`evstereo.recon.NetReconstructor`); a given one keeps its own.

    Raises:
        WeightsError: ``recon`` with ``recon_pretrained`` and no shipped weights.
    """

    def __init__(
        self,
        inputs: ModelInputs,
        *,
        device: str | torch.device = "cpu",
        reconstructor: Reconstructor | None = None,
        trainable: bool = False,
        precision: str = "float32",
    ) -> None:
        self.inputs = inputs
        self.device = torch.device(device)
        self.key = right_key(inputs.right)
        self.reconstructor = reconstructor
        if inputs.right == "recon" and reconstructor is None:
            self.reconstructor = build_reconstructor(
                inputs.recon or "firenet",
                pretrained=inputs.recon_pretrained,
                device=self.device,
                weights=inputs.recon_weights,
                precision=precision,
            )
        self.trainable: nn.Module | None = None
        if trainable:
            if self.reconstructor is None or getattr(self.reconstructor, "net", None) is None:
                raise ConfigError(
                    f"a trainable reconstructor needs a learned 'recon' input, not "
                    f"{inputs.describe()!r}"
                )
            self.trainable = self.reconstructor.net.train()

    @classmethod
    def from_config(
        cls, data: InputsConfig, *, left_channels: int, device: str | torch.device = "cpu"
    ) -> RightInput:
        """The front end of a training run's data config (:class:`evstereo.train.DataConfig`;
        its ``recon_trainable`` makes the reconstructor trainable)."""
        inputs = ModelInputs.from_config(data, left_channels=left_channels)
        return cls(inputs, device=device, trainable=bool(getattr(data, "recon_trainable", False)))

    def train(self, mode: bool = True) -> None:
        """Put a trainable reconstructor in training (or evaluation) mode."""
        if self.trainable is not None:
            self.trainable.train(mode)

    def describe(self) -> str:
        """The right input's label (:meth:`ModelInputs.describe`)."""
        return self.inputs.describe()

    # -- batches -----------------------------------------------------------------------------
    def left_of(self, batch: Mapping[str, Any]) -> torch.Tensor:
        """``batch["left"]`` as ``(N, C_l, H, W)`` float32 on the device (RGB turned to its
        luminance for a 1-channel model)."""
        left = batch["left"].to(self.device, torch.float32, non_blocking=True)
        if self.inputs.left_channels == 1 and left.shape[1] == 3:
            left = to_gray(left)
        return left

    def right_of(self, batch: Mapping[str, Any]) -> torch.Tensor:
        """The net's ``(N, C_r, H, W)`` right input of a collated batch: ``right_gray``, or
        the front end of ``right_voxel`` (with ``right_voxel_history`` for a model with
        ``recon_history``).

        Raises:
            ConfigError: the batch lacks the key the model needs.
        """
        if self.key not in batch:
            raise ConfigError(
                f"this model's right input is {self.describe()}; the batch has no {self.key!r}"
            )
        if self.inputs.right == "gray":
            return batch["right_gray"].to(self.device, torch.float32, non_blocking=True)
        return self.right_from_voxel(batch["right_voxel"], history=batch.get(HISTORY_KEY))

    def __call__(self, batch: Mapping[str, Any]) -> tuple[torch.Tensor, torch.Tensor]:
        """``(left, right)``: :meth:`left_of` and :meth:`right_of` of one batch."""
        return self.left_of(batch), self.right_of(batch)

    # -- voxel grids -------------------------------------------------------------------------
    def right_from_voxel(
        self,
        voxel: torch.Tensor,
        *,
        window_us: float | None = None,
        history: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The net's right input from voxel grids.

        Args:
            voxel: ``(N, B, H, W)`` float32 normalised voxel grids.
            window_us: their window length (for the filter reconstructor; default the
                model's ``window_ms``).
            history: ``(N, K, B, H, W)`` the ``inputs.recon_history`` windows before each
                voxel's, oldest first (required when the model was trained with history).

        Returns:
            ``(N, C_r, H, W)`` float32 on the device: the voxel itself, or the reconstructed
            ``(N, 1, H, W)`` image.

        Raises:
            ConfigError: the model takes the right gray frame, not events, or the history
                windows are missing or of another count.
            ShapeError: a voxel of another shape or bin count.
        """
        if self.inputs.right == "gray":
            raise ConfigError(
                "this model was trained on the right sensor's gray frame (intensity-intensity): "
                "give it the right image, not events"
            )
        voxel = voxel.to(self.device, torch.float32, non_blocking=True)
        if voxel.ndim != 4 or voxel.shape[1] != self.inputs.num_bins:
            raise ShapeError(
                f"voxel must be (N, {self.inputs.num_bins}, H, W), got {tuple(voxel.shape)}"
            )
        if self.inputs.right == "voxel":
            return voxel
        assert self.reconstructor is not None
        duration = float(window_us if window_us is not None else self.inputs.window_ms * 1e3)
        k = self.inputs.recon_history
        if k and (history is None or history.ndim != 5 or history.shape[1] != k):
            got = "none" if history is None else f"shape {tuple(history.shape)}"
            raise ConfigError(
                f"this model reconstructs after {k} earlier event windows: give them as "
                f"history (N, {k}, B, H, W), got {got} (for a data set: history_windows={k})"
            )
        windows = voxel[:, None]
        if k:
            history = history.to(self.device, torch.float32, non_blocking=True)
            windows = torch.cat([history, windows], dim=1)
        if self.trainable is not None and torch.is_grad_enabled():
            state = None
            for step in range(windows.shape[1]):
                image, state = self.trainable(windows[:, step], state)
        else:
            image = self.reconstructor.run_windows(windows, duration_us=duration)
        return image.to(self.device, torch.float32)

    # -- event streams -----------------------------------------------------------------------
    def windows_of(
        self,
        events: Events,
        *,
        t_end_us: int | None = None,
        window_ms: float | None = None,
        history: int | None = None,
    ) -> tuple[torch.Tensor, float]:
        """:func:`event_windows` with the model's bins, window (unless ``window_ms``) and
        ``recon_history`` (unless ``history``)."""
        return event_windows(
            events,
            num_bins=self.inputs.num_bins,
            window_ms=self.inputs.window_ms if window_ms is None else window_ms,
            history=self.inputs.recon_history if history is None else int(history),
            t_end_us=t_end_us,
        )

    def right_of_events(
        self, events: Events, *, t_end_us: int | None = None, window_ms: float | None = None
    ) -> torch.Tensor:
        """The net's ``(1, C_r, H, W)`` right input of the window ``[t_end - window, t_end)``
        of an event stream (after its history windows).

        Raises:
            EmptyWindowError: no event in the window.
        """
        windows, window_us = self.windows_of(events, t_end_us=t_end_us, window_ms=window_ms)
        return self.right_from_voxel(
            windows[-1][None],
            window_us=window_us,
            history=windows[None, :-1] if self.inputs.recon_history else None,
        )


def image_tensor(image: np.ndarray, channels: int) -> torch.Tensor:
    """``(H, W)`` or ``(H, W, 3)`` uint8, uint16 or float [0, 1] image -> ``(1, channels, H, W)``
    float32 in [0, 1] (RGB to luminance for 1 channel, gray repeated for 3).

    Raises:
        ShapeError: another shape or dtype, or non-finite values.
    """
    image = np.asarray(image)
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
        raise ShapeError(f"left must be an (H, W) or (H, W, 3) image, got shape {image.shape}")
    if image.dtype == np.uint8:
        values = image.astype(np.float32) / 255.0
    elif image.dtype == np.uint16:
        values = image.astype(np.float32) / 65535.0
    elif image.dtype.kind == "f":
        values = np.clip(image.astype(np.float32), 0.0, 1.0)
        if not np.all(np.isfinite(values)):
            raise ShapeError("left holds NaN or infinite values")
    else:
        raise ShapeError(f"left must be uint8, uint16 or float in [0, 1], got {image.dtype}")
    tensor = torch.from_numpy(np.ascontiguousarray(values))
    tensor = tensor[None] if tensor.ndim == 2 else tensor.permute(2, 0, 1)  # (C, H, W)
    if channels == 1 and tensor.shape[0] == 3:
        tensor = to_gray(tensor)
    elif channels == 3 and tensor.shape[0] == 1:
        tensor = tensor.expand(3, -1, -1)
    return tensor[None].contiguous()
