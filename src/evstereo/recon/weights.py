"""Weights of the reconstruction nets: a safetensors file and a JSON model card beside it.

``recon-<name>.safetensors`` holds the tensors (never pickle); ``recon-<name>.json`` holds the
card: the architecture config (enough to rebuild the net), the exact command that trained it,
its data, seed and metrics, the parameter count and the SHA-256 of the tensor file. Shipped
weights live in ``src/evstereo/weights/``. Both files are written atomically.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from evstereo.errors import ConfigError, WeightsError
from evstereo.fileio import atomic_path, write_text_atomic
from evstereo.recon.base import ReconNet

CARD_KEYS = ("command", "data", "seed", "metrics")
"""Keys that the caller's card must hold (``save_weights`` adds the rest)."""

TRAIN_HINT = (
    "train them with `evstereo train-recon --config configs/recon/train-{name}.yaml` (its "
    "export writes src/evstereo/weights/recon-{name}.safetensors and its .json card), or "
    "build the model "
    "with pretrained=False for random weights (for timing, or to train it yourself)"
)


def shipped_weights_path(name: str) -> Path:
    """Where the shipped weights of the reconstruction net ``name`` live (they may not)."""
    import evstereo.weights

    return Path(evstereo.weights.__file__).resolve().parent / f"recon-{name}.safetensors"


def card_path(weights_path: str | Path) -> Path:
    """The model card beside a ``.safetensors`` file (same stem, ``.json``)."""
    return Path(weights_path).with_suffix(".json")


def save_weights(
    model: ReconNet, config: Any, path: str | Path, card: Mapping[str, Any]
) -> tuple[Path, Path]:
    """Write ``model``'s tensors to ``path`` and its model card beside it.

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
    from safetensors.torch import save_file

    from evstereo.config import to_dict

    missing = [key for key in CARD_KEYS if key not in card]
    if missing:
        raise ConfigError(f"a model card needs the keys {list(CARD_KEYS)}; missing {missing}")
    if config != model.config:
        raise ConfigError(f"config {config} does not match the model's {model.config}")
    path = Path(path)
    if path.suffix != ".safetensors":
        raise ConfigError(f"weights must be saved to a .safetensors path, got {path}")
    tensors = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    config_json = json.dumps(to_dict(config), sort_keys=True)
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp), metadata={"config": config_json})
    full_card = {
        **dict(card),
        "architecture": to_dict(config),
        "parameters": model.num_parameters(),
        "format": "safetensors",
        "weights_file": path.name,
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
    }
    card_file = write_text_atomic(
        card_path(path), json.dumps(full_card, indent=2, sort_keys=False) + "\n"
    )
    return path, card_file


def read_card(path: str | Path) -> dict[str, Any]:
    """The model card beside the ``.safetensors`` file ``path``.

    Raises:
        WeightsError: the card is missing, not JSON, or lacks ``architecture``.
    """
    card_file = card_path(path)
    if not card_file.is_file():
        raise WeightsError(f"the model card {card_file} of the weights {path} is missing")
    try:
        card = json.loads(card_file.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise WeightsError(f"the model card {card_file} is not valid JSON: {exc}") from exc
    if not isinstance(card, dict) or not isinstance(card.get("architecture"), dict):
        raise WeightsError(f"the model card {card_file} has no 'architecture' mapping")
    return card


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
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    from evstereo.recon.registry import build_net, config_from_dict

    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"weights file {path} does not exist")
    card = read_card(path)
    expected = card.get("sha256")
    if expected is not None and hashlib.sha256(path.read_bytes()).hexdigest() != expected:
        raise WeightsError(
            f"{path} does not match the SHA-256 in its card {card_path(path)}; "
            "the file is corrupt or the card belongs to other weights"
        )
    try:
        config = config_from_dict(card["architecture"])
    except (ConfigError, ValueError) as exc:
        raise WeightsError(f"the model card {card_path(path)}: {exc}") from exc
    net = build_net(config)
    try:
        tensors = load_file(str(path))
    except (SafetensorError, OSError) as exc:
        raise WeightsError(f"{path} is not a readable safetensors file: {exc}") from exc
    try:
        net.load_state_dict(tensors, strict=True)
    except RuntimeError as exc:
        raise WeightsError(f"the tensors of {path} do not fit {config}: {exc}") from exc
    return net.eval()
