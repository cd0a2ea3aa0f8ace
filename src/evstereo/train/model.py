"""The net a run starts from: random weights, or weights of another run (``init_from``).

``init_from`` reads a training checkpoint or exported weights. Its architecture may differ from
the run's in the right modality (a net pre-trained on gray-gray pairs fine-tuned on
reconstructions or voxel grids) and, with ``split_features``, in feature sharing (a ``shared``
net copied into a ``modality_specific`` one). Input stems that the source lacks (a 5-bin voxel
stem for a net pre-trained on 1-channel images) start from random weights and are listed in the
result; any other missing or extra tensor is an error.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from evstereo.config import from_dict
from evstereo.errors import ConfigError, TrainingError
from evstereo.modelcard import read_card, read_tensors
from evstereo.runs.checkpoint import load_checkpoint
from evstereo.stereo import Modality, StereoConfig, StereoNet, build, to_modality_specific
from evstereo.stereo.weights import architecture_of, own_recon_weights
from evstereo.train.config import TrainConfig, check_right_modality, right_modality_for

NEW_TENSOR_PREFIX = "features.stems."
"""Tensors under this prefix may be absent from ``init_from`` weights (new input stems)."""


@dataclass(frozen=True)
class InitReport:
    """What :func:`initial_model` did.

    Attributes:
        source: the ``init_from`` path, or ``None`` for random weights.
        source_architecture: the source's :class:`StereoConfig`, or ``None``.
        new_tensors: tensors of the net that the source did not have (random init).
        split_features: whether a shared source was split.
    """

    source: str | None
    source_architecture: StereoConfig | None
    new_tensors: tuple[str, ...]
    split_features: bool

    def as_card(self) -> dict[str, Any] | None:
        """Plain data for a model card (``None`` for random weights)."""
        if self.source is None:
            return None
        return {
            "path": self.source,
            "split_features": self.split_features,
            "new_tensors": list(self.new_tensors),
        }


def read_init_source(path: str | Path) -> tuple[StereoConfig, dict[str, torch.Tensor]]:
    """``(architecture, state_dict)`` of a checkpoint (``.pt``) or exported ``.safetensors``.

    Raises:
        ConfigError: the path does not exist or has another suffix.
        TrainingError / WeightsError: the file does not read.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"init_from.path {path} does not exist")
    if path.suffix == ".safetensors":
        tensors, card = read_tensors(path)
        return architecture_of(card, where=str(path)), tensors
    if path.suffix == ".pt":
        state = load_checkpoint(path)
        model = state["config"].get("model")
        if not isinstance(model, dict):
            raise TrainingError(f"checkpoint {path} holds no architecture in its config")
        return from_dict(StereoConfig, model, where=f"{path} model"), state["model"]
    raise ConfigError(
        f"init_from.path must be a checkpoint (.pt) or weights (.safetensors), got {path}"
    )


def target_architecture(config: TrainConfig, source: StereoConfig | None) -> StereoConfig:
    """The run's architecture: ``config.model``, or the source's adapted to the data."""
    if config.model is not None:
        return config.model
    if source is None:
        raise ConfigError("no architecture: give 'model' or 'init_from'")
    split = config.init_from is not None and config.init_from.split_features
    target = dataclasses.replace(
        source,
        right_modality=Modality(**right_modality_for(config.data)),
        feature_sharing="modality_specific" if split else source.feature_sharing,
    )
    check_right_modality(target, config.data)
    return target


def _load_into(net: StereoNet, tensors: dict[str, torch.Tensor], where: str) -> tuple[str, ...]:
    try:
        missing, unexpected = net.load_state_dict(tensors, strict=False)
    except RuntimeError as exc:
        raise ConfigError(
            f"the weights of {where} do not fit the run's architecture: {exc}"
        ) from exc
    bad_missing = [k for k in missing if not k.startswith(NEW_TENSOR_PREFIX)]
    if unexpected or bad_missing:
        raise ConfigError(
            f"the weights of {where} do not fit the run's architecture: missing "
            f"{bad_missing[:6]}, unexpected {list(unexpected)[:6]}"
        )
    return tuple(missing)


def _split_name(name: str, model: StereoConfig) -> str:
    """``features.stems.c<C>.x`` of a shared net -> ``features.stems.<kind>.x`` after the split."""
    head, _, rest = name[len(NEW_TENSOR_PREFIX) :].partition(".")
    kinds = [m.kind for m in model.modalities if f"c{m.channels}" == head]
    return f"{NEW_TENSOR_PREFIX}{kinds[-1]}.{rest}" if kinds else name


def initial_model(config: TrainConfig) -> tuple[StereoNet, StereoConfig, InitReport]:
    """Build the net a fresh run starts from (seed the RNGs first).

    Returns:
        ``(net, architecture, report)``; ``net.config == architecture``.

    Raises:
        ConfigError: weights that do not fit, a split of a net that is not shared, or a
            right modality that does not fit the data.
    """
    init = config.init_from
    if init is None:
        model = target_architecture(config, None)
        return build(model), model, InitReport(None, None, (), False)
    source, tensors = read_init_source(init.path)
    model = target_architecture(config, source)
    where = str(init.path)
    if init.split_features:
        if source.feature_sharing != "shared":
            raise ConfigError(
                f"init_from.split_features needs a shared net, but {where} is "
                f"'{source.feature_sharing}'"
            )
        shared = build(dataclasses.replace(model, feature_sharing="shared"))
        new = _load_into(shared, tensors, where)
        net = to_modality_specific(shared)
        new = tuple(_split_name(name, model) for name in new)
        if net.config != model:
            raise ConfigError(
                f"splitting {where} gives {net.config}, which differs from model {model}"
            )
    else:
        net = build(model)
        new = _load_into(net, tensors, where)
    return net, model, InitReport(where, source, new, init.split_features)


def inherited_reconstructor(config: TrainConfig) -> Path | None:
    """The fine-tuned reconstructor that ``init_from`` weights were trained with, when the run
    should keep it: a ``recon`` right input, no ``data.recon_weights`` of its own, and a source
    card that names its reconstruction weights (a run with ``data.recon_trainable``, see
    :func:`evstereo.stereo.weights.own_recon_weights`). Otherwise None, and the run's data config
    decides.

    Raises:
        ConfigError: the source is such a run's checkpoint (``.pt``), whose reconstructor has
            no file to load: start from its ``model.safetensors`` instead.
        WeightsError: the source card names its reconstructor and the file is missing.
    """
    init, data = config.init_from, config.data
    if init is None or data.right_input != "recon" or data.recon_weights is not None:
        return None
    path = Path(init.path)
    if path.suffix == ".pt":
        trained = (load_checkpoint(path)["config"].get("data") or {}).get("recon_trainable")
        if trained:
            raise ConfigError(
                f"init_from.path {path} is a checkpoint of a run that fine-tuned its "
                "reconstructor; start from its model.safetensors, which names the "
                "reconstructor's weights"
            )
        return None

    return own_recon_weights(read_card(path), path.parent)
