"""Trained weights on disk: a safetensors file (never pickle) and a JSON model card beside it.

The card holds the caller's part (at least the exact ``command`` that trained the net, its
``data``, ``seed`` and ``metrics``) plus what :func:`save_with_card` adds: the architecture as
plain data (enough to rebuild the net), the parameter count, the file name and the SHA-256 of
the tensor file, which :func:`read_tensors` checks. Both files are written atomically. The
reconstruction nets (:mod:`evstereo.recon.weights`) and the stereo nets
(:mod:`evstereo.stereo.weights`) store their weights this way.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

from evstereo.config import to_dict
from evstereo.errors import ConfigError, WeightsError
from evstereo.fileio import atomic_path, write_text_atomic

CARD_KEYS = ("command", "data", "seed", "metrics")
"""Keys the caller's part of a card must hold."""


class ConfiguredNet(Protocol):
    """A net with a frozen config dataclass and a parameter count."""

    config: Any

    def state_dict(self) -> Mapping[str, Any]: ...

    def num_parameters(self) -> int: ...


def card_path(weights_path: str | Path) -> Path:
    """The model card beside a ``.safetensors`` file (same stem, ``.json``)."""
    return Path(weights_path).with_suffix(".json")


def sha256_of(path: str | Path) -> str:
    """The hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def save_with_card(
    net: ConfiguredNet,
    path: str | Path,
    card: Mapping[str, Any],
    *,
    metadata_key: str = "architecture",
) -> tuple[Path, Path]:
    """Write ``net``'s tensors (parameters and buffers) to ``path`` and its card beside it.

    Args:
        net: the net (not wrapped in DDP).
        path: a ``.safetensors`` path; the card goes to the same stem with ``.json``.
        card: the caller's part of the card (:data:`CARD_KEYS` at least; others are kept).
        metadata_key: the safetensors metadata key under which the architecture is stored
            too (as JSON), so the tensor file describes itself.

    Returns:
        ``(weights_path, card_path)``.

    Raises:
        ConfigError: a card without a required key, or a path that is not ``.safetensors``.
    """
    from safetensors.torch import save_file

    missing = [key for key in CARD_KEYS if key not in card]
    if missing:
        raise ConfigError(f"a model card needs the keys {list(CARD_KEYS)}; missing {missing}")
    path = Path(path)
    if path.suffix != ".safetensors":
        raise ConfigError(f"weights must be saved to a .safetensors path, got {path}")
    tensors = {k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}
    architecture = to_dict(net.config)
    with atomic_path(path) as tmp:
        save_file(
            tensors, str(tmp), metadata={metadata_key: json.dumps(architecture, sort_keys=True)}
        )
    full = {
        **dict(card),
        "architecture": architecture,
        "parameters": net.num_parameters(),
        "format": "safetensors",
        "weights_file": path.name,
        "sha256": sha256_of(path),
    }
    card_file = write_text_atomic(card_path(path), json.dumps(full, indent=2) + "\n")
    return path, card_file


def read_card(path: str | Path) -> dict[str, Any]:
    """The model card beside the ``.safetensors`` file ``path``.

    Raises:
        WeightsError: a missing or unreadable card, or one without ``architecture``.
    """
    card_file = card_path(path)
    if not card_file.is_file():
        raise WeightsError(f"the model card {card_file} of the weights {path} is missing")
    try:
        card = json.loads(card_file.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise WeightsError(f"the model card {card_file} is not valid JSON: {exc}") from exc
    if not isinstance(card, dict) or not isinstance(card.get("architecture"), dict):
        raise WeightsError(f"the model card {card_file} has no 'architecture' mapping")
    return card


def read_tensors(path: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(tensors, card)`` of a ``.safetensors`` file, its checksum checked against the card.

    Raises:
        WeightsError: a missing or corrupt file, or a checksum that differs.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"weights file {path} does not exist")
    card = read_card(path)
    expected = card.get("sha256")
    if expected is not None and sha256_of(path) != expected:
        raise WeightsError(
            f"{path} does not match the SHA-256 in its card {card_path(path)}; the file is "
            "corrupt or the card belongs to other weights"
        )
    try:
        tensors = load_file(str(path))
    except (SafetensorError, OSError) as exc:
        raise WeightsError(f"{path} is not a readable safetensors file: {exc}") from exc
    return tensors, card
