"""Stereo weights on disk: ``model.safetensors`` plus a ``model.json`` model card.

The card holds the architecture (a :class:`~evstereo.stereo.StereoConfig` as plain data, enough
to rebuild the net through :func:`evstereo.stereo.build`), the exact command that trained it,
its data, seed and mode, the metrics it reached, the parameter count, the git revision and the
SHA-256 of the tensor file. :func:`export_weights` copies a run's weights under a new name (for
shipping into ``src/evstereo/weights/``); :func:`load_stereo_weights` rebuilds the net. They
live beside the nets, so prediction and evaluation load weights without the trainers
(``evstereo.train.export`` re-exports them).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from evstereo.config import from_dict
from evstereo.errors import ConfigError, WeightsError
from evstereo.fileio import write_bytes_atomic, write_text_atomic
from evstereo.modelcard import CARD_KEYS, card_path, read_card, read_tensors, save_with_card
from evstereo.stereo.base import StereoNet
from evstereo.stereo.config import StereoConfig
from evstereo.stereo.registry import build

WEIGHTS_NAME = "model.safetensors"
RECON_WEIGHTS_NAME = "recon.safetensors"
"""A run's fine-tuned reconstructor (``data.recon_trainable``), named in its card's
``data.recon_weights`` relative to the card's folder."""
__all__ = [
    "CARD_KEYS",
    "RECON_WEIGHTS_NAME",
    "WEIGHTS_NAME",
    "architecture_of",
    "card_path",
    "export_weights",
    "load_stereo_weights",
    "read_card",
    "save_stereo_weights",
]


def save_stereo_weights(net: StereoNet, path: str | Path, card: Mapping[str, Any]) -> Path:
    """Write ``net``'s tensors to ``path`` and its card beside it
    (:func:`evstereo.modelcard.save_with_card`).

    Args:
        net: the trained net (not wrapped in DDP).
        path: a ``.safetensors`` path; the card goes to the same stem with ``.json``.
        card: at least ``command``, ``data``, ``seed`` and ``metrics``; other keys are kept.

    Returns:
        The weights path.

    Raises:
        ConfigError: a card without a required key, or a path that is not ``.safetensors``.
    """
    return save_with_card(net, path, card, metadata_key="architecture")[0]


def architecture_of(card: Mapping[str, Any], where: str = "model card") -> StereoConfig:
    """The :class:`StereoConfig` a card describes (WeightsError when it does not parse)."""
    try:
        return from_dict(StereoConfig, card["architecture"], where=f"{where} architecture")
    except ConfigError as exc:
        raise WeightsError(str(exc)) from exc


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
    tensors, card = read_tensors(path)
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
    ``exported_from`` are updated. Reconstruction weights that the card names (see
    :func:`own_recon_weights`: a reconstructor fine-tuned with the net, or one the run was
    given) go along as ``<name>.recon.safetensors`` with their card, and the exported card
    names that copy. Use it to ship weights into ``src/evstereo/weights/``.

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
    _, card = read_tensors(source)  # checks the checksum
    target = Path(dest) / f"{name}.safetensors"
    card = {**card, "weights_file": target.name, "exported_from": _where(run_dir)}
    own_recon = own_recon_weights(card, source.parent)
    if own_recon is not None:
        read_tensors(own_recon)  # checks the reconstructor's checksum too
        recon_target = Path(dest) / f"{name}.recon.safetensors"
        recon_card = {**read_card(own_recon), "weights_file": recon_target.name}
        write_bytes_atomic(recon_target, own_recon.read_bytes())
        write_text_atomic(card_path(recon_target), json.dumps(recon_card, indent=2) + "\n")
        card["data"] = {**card["data"], "recon_weights": recon_target.name}
    write_bytes_atomic(target, source.read_bytes())
    write_text_atomic(card_path(target), json.dumps(card, indent=2) + "\n")
    return target


def _where(run_dir: str | Path) -> str:
    """``run_dir`` relative to the working folder when it lies inside it (a shipped card names no
    folder of the machine that exported it), else its absolute path."""
    path, here = Path(run_dir).resolve(), Path.cwd().resolve()
    return path.relative_to(here).as_posix() if path.is_relative_to(here) else str(path)


def own_recon_weights(card: Mapping[str, Any], folder: str | Path) -> Path | None:
    """The reconstruction weights a stereo card names in ``data.recon_weights`` (relative to
    ``folder``, the card's folder, as a run with ``data.recon_trainable`` writes them), or None
    for the shipped ones.

    Raises:
        WeightsError: the card names a file that is missing.
    """
    data = card.get("data")
    name = data.get("recon_weights") if isinstance(data, Mapping) else None
    if not name:
        return None
    path = Path(folder) / str(name)  # an absolute name stays as it is
    if not path.is_file():
        raise WeightsError(
            f"the model card in {folder} names its reconstruction weights {name}, which are "
            "missing; keep them along with the stereo weights"
        )
    return path
