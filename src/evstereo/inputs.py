"""The right-input front end: events (or the right gray frame) -> the stereo net's right tensor.

One vocabulary and one object serve training, :class:`~evstereo.pipeline.StereoPipeline`,
evaluation and the classical matchers:

* :data:`RightInputKind`: ``"gray"`` (the right sensor's gray frame), ``"voxel"`` (the voxel
  grid fed directly) or ``"recon"`` (an image reconstructed from the voxel grid), with
  :data:`MODALITY_OF` giving the stereo net's modality kind of each;
* :class:`ModelInputs`: what a model takes, read from its card (:meth:`ModelInputs.from_card`)
  or from a training run's data config (:meth:`ModelInputs.from_config`);
* :class:`RightInput`: built from a :class:`ModelInputs`, it holds the reconstructor and is the
  only code that turns voxel grids (with their history windows) or event streams into the net's
  ``(N, C_r, H, W)`` right input.

Examples:
    >>> front = RightInput(ModelInputs(right="voxel", num_bins=3))
    >>> front(
    ...     {"left": torch.rand(1, 3, 8, 8), "right_voxel": torch.zeros(1, 3, 8, 8)}
    ... )[1].shape
    torch.Size([1, 3, 8, 8])
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
import torch
from torch import nn

from evstereo.data.synthetic import HISTORY_KEY
from evstereo.errors import ConfigError, EmptyWindowError, ShapeError, WeightsError
from evstereo.events import voxel_windows
from evstereo.images import to_gray
from evstereo.recon import build as build_reconstructor

if TYPE_CHECKING:
    from evstereo.events import Events
    from evstereo.recon import Reconstructor

RightInputKind = Literal["gray", "voxel", "recon"]
"""What the stereo net's right input is made of."""

MODALITY_OF: dict[str, str] = {"gray": "image", "voxel": "voxel", "recon": "recon"}
"""The stereo net's modality kind (:class:`evstereo.stereo.Modality`) of each right input."""

RIGHT_INPUTS: tuple[str, ...] = tuple(MODALITY_OF)
"""The known right inputs."""


def check_right_input(right: str, where: str = "right_input") -> str:
    """``right`` when it is a known right input, else :class:`ConfigError` listing them."""
    if right not in MODALITY_OF:
        raise ConfigError(f"{where} must be one of {list(RIGHT_INPUTS)}, got {right!r}")
    return right


def right_input_of_modality(kind: str) -> str:
    """The right input that feeds a net's right modality ``kind`` (``image`` -> ``gray``;
    an unknown kind reads as ``recon``, as cards written before the kind was checked)."""
    return {modality: right for right, modality in MODALITY_OF.items()}.get(kind, "recon")


def right_modality(right: str, num_bins: int) -> dict[str, Any]:
    """The ``{"kind", "channels"}`` right modality of a net fed ``right`` (``B`` channels for
    the voxel grid, 1 otherwise)."""
    check_right_input(right)
    return {"kind": MODALITY_OF[right], "channels": int(num_bins) if right == "voxel" else 1}


def right_key(right: str) -> str:
    """The sample key that feeds the right input (``recon`` reconstructs from the voxel)."""
    return "right_gray" if right == "gray" else "right_voxel"


def right_input_label(right: str, history: int = 0) -> str:
    """``right`` (``gray``, ``voxel``, ``recon:<name>``), with ``+<K> windows`` for a
    reconstruction after ``K`` earlier windows: how reports name a right input."""
    return f"{right}+{history} windows" if history else right


def recon_weights_tag(weights: str | Path | None) -> str:
    """`` (<folder>/<file>)`` naming reconstruction weights that are not the shipped ones (empty
    for those): how reports tell reconstructors of one architecture apart."""
    if weights is None:
        return ""
    path = Path(weights)
    return f" ({path.parent.name}/{path.name})"


class InputsConfig(Protocol):
    """The fields of a data config that say what a net's inputs are
    (:class:`evstereo.train.DataConfig` has them)."""

    right_input: str
    num_bins: int
    window_ms: float
    recon: str
    recon_pretrained: bool
    recon_weights: Any
    recon_history: int


@dataclass(frozen=True)
class ModelInputs:
    """What a stereo model takes (read from its card or its run's data config).

    Attributes:
        left_channels: 1 (luminance of the left frame) or 3 (RGB).
        right: the right input (:data:`RightInputKind`).
        num_bins: voxel bins ``B``.
        window_ms: event window before the left frame, milliseconds.
        recon: reconstructor name when ``right == "recon"``.
        recon_pretrained: load the shipped reconstruction weights (false: random weights).
        recon_weights: a ``.safetensors`` file of reconstruction weights, or None.
        recon_history: earlier windows (each ``window_ms`` long) the reconstructor steps
            through before the frame's own window; 0: one window from a fresh state.
    """

    left_channels: int = 1
    right: RightInputKind = "recon"
    num_bins: int = 5
    window_ms: float = 50.0
    recon: str | None = None
    recon_pretrained: bool = True
    recon_weights: str | None = None
    recon_history: int = 0

    @classmethod
    def from_config(cls, data: InputsConfig, *, left_channels: int) -> ModelInputs:
        """The inputs of a training run's data config (:class:`evstereo.train.DataConfig`)."""
        recon = data.right_input == "recon"
        return cls(
            left_channels=int(left_channels),
            right=check_right_input(data.right_input, "data.right_input"),  # type: ignore[arg-type]
            num_bins=int(data.num_bins),
            window_ms=float(data.window_ms),
            recon=str(data.recon) if recon else None,
            recon_pretrained=bool(data.recon_pretrained),
            recon_weights=None if data.recon_weights is None else str(data.recon_weights),
            recon_history=int(data.recon_history),
        )

    @classmethod
    def from_card(
        cls,
        card: Mapping[str, Any],
        where: str = "model card",
        folder: str | Path | None = None,
    ) -> ModelInputs:
        """Read the inputs from a card: its architecture's modalities, and its ``data``
        mapping (the run's data config: ``right_input``, ``num_bins``, ``window_ms``,
        ``recon``, ``recon_pretrained``, ``recon_weights``, ``recon_history``), or an ``inputs``
        mapping with the same keys, which wins. A relative ``recon_weights`` (the model's own
        fine-tuned reconstructor) is taken from ``folder``, the card's folder.

        Raises:
            WeightsError: the card's inputs contradict its architecture.
        """
        arch = card.get("architecture", {})
        left = arch.get("left_modality", {}) or {}
        right = arch.get("right_modality", {}) or {}
        data = card.get("data")
        fields: dict[str, Any] = dict(data) if isinstance(data, Mapping) else {}
        if isinstance(card.get("inputs"), Mapping):
            fields.update(card["inputs"])
        modality_kind = right_input_of_modality(str(right.get("kind", "recon")))
        kind = str(fields.get("right_input", modality_kind))
        if kind != modality_kind:
            raise WeightsError(
                f"{where}: the data's right_input '{kind}' does not fit the architecture's "
                f"right modality '{right.get('kind')}'"
            )
        num_bins = int(fields.get("num_bins", right.get("channels", 5) if kind == "voxel" else 5))
        if kind == "voxel" and int(right.get("channels", num_bins)) != num_bins:
            raise WeightsError(
                f"{where}: num_bins {num_bins} differs from the voxel modality's "
                f"{right.get('channels')} channels"
            )
        weights = fields.get("recon_weights")
        if weights is not None and folder is not None:
            weights = Path(folder) / str(weights)  # an absolute path stays as it is
        history = fields.get("recon_history")
        if history is None:  # cards written before the key was recorded in "data"
            trained = (card.get("train_config") or {}).get("data") or {}
            history = trained.get("recon_history", 0) if isinstance(trained, Mapping) else 0
        history = int(history or 0)
        if history < 0 or (history and kind != "recon"):
            raise WeightsError(
                f"{where}: recon_history {history} needs a 'recon' right input and must be >= 0"
            )
        return cls(
            left_channels=int(left.get("channels", 1)),
            right=kind,  # type: ignore[arg-type]
            num_bins=num_bins,
            window_ms=float(fields.get("window_ms", 50.0)),
            recon=str(fields.get("recon", "firenet")) if kind == "recon" else None,
            recon_pretrained=bool(fields.get("recon_pretrained", True)),
            recon_weights=None if weights is None else str(weights),
            recon_history=history,
        )

    def describe(self) -> str:
        """A short label of the right input: ``gray``, ``voxel``, ``recon:<name>`` (with
        :func:`recon_weights_tag` for weights that are not the shipped ones) or, with history,
        ``recon:<name>+<K> windows``."""
        if self.right != "recon":
            return self.right
        label = f"recon:{self.recon}{recon_weights_tag(self.recon_weights)}"
        return right_input_label(label, self.recon_history)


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
    window_us = round(float(window_ms) * 1e3)
    if window_us <= 0:
        raise ConfigError(f"window_ms must be > 0, got {window_ms}")
    if t_end_us is None:
        if len(events) == 0:
            raise EmptyWindowError("the event stream is empty; there is nothing to match")
        t_end_us = int(events.t[-1]) + 1
    t_end = int(t_end_us)
    window = events.window(t_end - window_us, t_end)
    if len(window) == 0:
        raise EmptyWindowError(
            f"no events in the window [{t_end - window_us}, {t_end}) us; the stream spans "
            f"[{int(events.t[0]) if len(events) else 0}, "
            f"{int(events.t[-1]) if len(events) else 0}] us (set --t-end-us / --window-ms)"
        )
    grids = voxel_windows(events, t_end, window_us, int(history) + 1, int(num_bins))
    return torch.from_numpy(grids), float(window_us)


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


__all__ = [
    "MODALITY_OF",
    "RIGHT_INPUTS",
    "ModelInputs",
    "RightInput",
    "RightInputKind",
    "check_right_input",
    "event_windows",
    "image_tensor",
    "recon_weights_tag",
    "right_input_label",
    "right_input_of_modality",
    "right_key",
    "right_modality",
]
