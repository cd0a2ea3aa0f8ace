"""Final weights of a stereo run: ``model.safetensors`` plus a ``model.json`` model card.

The card holds the architecture (a :class:`~evstereo.stereo.StereoConfig` as plain data, enough
to rebuild the net through :func:`evstereo.stereo.build`), the exact command that trained it,
its data, seed and mode, the metrics it reached, the parameter count, the git revision and the
SHA-256 of the tensor file. :func:`export_weights` copies a run's weights under a new name (for
shipping into ``src/evstereo/weights/``); :func:`load_stereo_weights` rebuilds the net.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from evstereo.config import from_dict, to_dict
from evstereo.errors import ConfigError, WeightsError
from evstereo.fileio import atomic_path, write_bytes_atomic, write_text_atomic
from evstereo.stereo import StereoConfig, StereoNet, build

WEIGHTS_NAME = "model.safetensors"
CARD_KEYS = ("command", "data", "seed", "metrics")
"""Keys the caller's part of a card must hold (:func:`save_stereo_weights` adds the rest)."""


def card_path(weights_path: str | Path) -> Path:
    """The model card beside a ``.safetensors`` file (same stem, ``.json``)."""
    return Path(weights_path).with_suffix(".json")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_stereo_weights(net: StereoNet, path: str | Path, card: Mapping[str, Any]) -> Path:
    """Write ``net``'s tensors (parameters and buffers) to ``path`` and its card beside it.

    Args:
        net: the trained net (not wrapped in DDP).
        path: a ``.safetensors`` path; the card goes to the same stem with ``.json``.
        card: at least ``command``, ``data``, ``seed`` and ``metrics``; other keys are kept.

    Returns:
        The weights path.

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
        save_file(tensors, str(tmp), metadata={"architecture": json.dumps(architecture)})
    full = {
        **dict(card),
        "architecture": architecture,
        "parameters": net.num_parameters(),
        "format": "safetensors",
        "weights_file": path.name,
        "sha256": _sha256(path),
    }
    write_text_atomic(card_path(path), json.dumps(full, indent=2) + "\n")
    return path


def read_card(path: str | Path) -> dict[str, Any]:
    """The card beside the ``.safetensors`` file ``path``.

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


def architecture_of(card: Mapping[str, Any], where: str = "model card") -> StereoConfig:
    """The :class:`StereoConfig` a card describes (WeightsError when it does not parse)."""
    try:
        return from_dict(StereoConfig, card["architecture"], where=f"{where} architecture")
    except ConfigError as exc:
        raise WeightsError(str(exc)) from exc


def read_stereo_tensors(path: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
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
    if expected is not None and _sha256(path) != expected:
        raise WeightsError(
            f"{path} does not match the SHA-256 in its card {card_path(path)}; the file is "
            "corrupt or the card belongs to other weights"
        )
    try:
        tensors = load_file(str(path))
    except (SafetensorError, OSError) as exc:
        raise WeightsError(f"{path} is not a readable safetensors file: {exc}") from exc
    return tensors, card


def load_stereo_weights(path: str | Path) -> StereoNet:
    """Rebuild the net of a card with :func:`evstereo.stereo.build` and load its tensors.

    Args:
        path: the ``.safetensors`` file (``.json`` card beside it).

    Returns:
        The net in eval mode on the CPU.

    Raises:
        WeightsError: missing or corrupt files, an unknown architecture, tensors that do not
            fit it.
    """
    tensors, card = read_stereo_tensors(path)
    config = architecture_of(card, where=str(card_path(path)))
    try:
        net = build(config)
    except ConfigError as exc:
        raise WeightsError(f"{card_path(path)}: {exc}") from exc
    try:
        net.load_state_dict(tensors, strict=True)
    except RuntimeError as exc:
        raise WeightsError(f"the tensors of {path} do not fit {config.name}: {exc}") from exc
    return net.eval()


def export_weights(run_dir: str | Path, dest: str | Path, name: str) -> Path:
    """Copy a run's final weights and card to ``dest/<name>.safetensors`` and ``<name>.json``.

    The copy is checked against the card's checksum first; the card's ``weights_file`` and
    ``exported_from`` are updated. Use it to ship weights into ``src/evstereo/weights/``.

    Args:
        run_dir: a finished run's folder (``model.safetensors``, ``model.json``).
        dest: the folder to write to (created).
        name: the new stem, e.g. ``"stereo-aanet-firenet"``.

    Returns:
        The new ``.safetensors`` path.

    Raises:
        WeightsError: the run has no final weights, or they fail their checksum.
        ConfigError: a ``name`` with a path separator or a suffix.
    """
    if not name or "/" in name or "\\" in name or name.endswith((".safetensors", ".json")):
        raise ConfigError(f"name must be a bare file stem like 'stereo-aanet', got {name!r}")
    source = Path(run_dir) / WEIGHTS_NAME
    if not source.is_file():
        raise WeightsError(
            f"{run_dir} has no {WEIGHTS_NAME}; the run has not finished (train it to the end)"
        )
    read_stereo_tensors(source)  # checks the checksum
    card = read_card(source)
    target = Path(dest) / f"{name}.safetensors"
    write_bytes_atomic(target, source.read_bytes())
    card = {**card, "weights_file": target.name, "exported_from": str(Path(run_dir).resolve())}
    write_text_atomic(card_path(target), json.dumps(card, indent=2) + "\n")
    return target
