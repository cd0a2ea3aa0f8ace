"""The right-input vocabulary and :class:`ModelInputs`: what a stereo model takes, read from its
card or from a training run's data config."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Protocol

from evstereo.errors import ConfigError, WeightsError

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
