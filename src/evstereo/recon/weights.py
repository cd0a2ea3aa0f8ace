"""Weights of the reconstruction nets: a safetensors file and a JSON model card beside it.

``recon-<name>.safetensors`` holds the tensors (never pickle); ``recon-<name>.json`` holds the
card: the architecture config (enough to rebuild the net), the exact command that trained it,
its data, seed and metrics, the parameter count and the SHA-256 of the tensor file. Shipped
weights live in ``src/evstereo/weights/``. Both files are written atomically.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import evstereo.weights
from evstereo.errors import ConfigError, WeightsError
from evstereo.modelcard import CARD_KEYS, card_path, read_card, read_tensors, save_with_card
from evstereo.recon.base import ReconNet

__all__ = ["CARD_KEYS", "card_path", "load_weights", "read_card", "save_weights"]

TRAIN_HINT = (
    "train them with `evstereo train-recon --config configs/recon/train-{name}.yaml` (its "
    "export writes src/evstereo/weights/recon-{name}.safetensors and its .json card), or "
    "build the model "
    "with pretrained=False for random weights (for timing, or to train it yourself)"
)


def shipped_weights_path(name: str) -> Path:
    """Where the shipped weights of the reconstruction net ``name`` live (they may not)."""
    return Path(evstereo.weights.__file__).resolve().parent / f"recon-{name}.safetensors"


def save_weights(
    model: ReconNet, config: Any, path: str | Path, card: Mapping[str, Any]
) -> tuple[Path, Path]:
    """Write ``model``'s tensors to ``path`` and its model card beside it
    (:func:`evstereo.modelcard.save_with_card`).

    Args:
        model: the net.
        config: its frozen config dataclass (must equal ``model.config``).
        path: the ``.safetensors`` path; the card goes to the same stem with ``.json``.
        card: the caller's part of the card, with at least ``command`` (the exact command that
            trained it), ``data``, ``seed`` and ``metrics``; any other keys are kept.

    Returns:
        ``(weights_path, card_path)``.

    Raises:
        ConfigError: the card lacks a required key, or ``config`` is not ``model.config``.
    """
    if config != model.config:
        raise ConfigError(f"config {config} does not match the model's {model.config}")
    return save_with_card(model, path, card, metadata_key="config")


def load_weights(path: str | Path) -> ReconNet:
    """Rebuild a net from its model card and load its tensors.

    Args:
        path: the ``.safetensors`` file (its ``.json`` card beside it).

    Returns:
        The net in eval mode, on the CPU.

    Raises:
        WeightsError: a missing file, a card that names no known architecture, a checksum
            that differs, or tensors that do not fit the architecture.
    """
    from evstereo.recon.registry import build_net, config_from_dict  # it imports this module

    tensors, card = read_tensors(path)
    try:
        config = config_from_dict(card["architecture"])
    except (ConfigError, ValueError) as exc:
        raise WeightsError(f"the model card {card_path(path)}: {exc}") from exc
    net = build_net(config)
    try:
        net.load_state_dict(tensors, strict=True)
    except RuntimeError as exc:
        raise WeightsError(f"the tensors of {path} do not fit {config}: {exc}") from exc
    return net.eval()
