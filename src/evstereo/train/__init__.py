"""Training of the stereo nets: supervised pre-training and self-supervised fine-tuning.

:func:`train` runs one loop (config, distributed set-up from torchrun's variables, data, model
from scratch or resume, optimizer, loop) from a :class:`TrainConfig`; checkpoints resume to the
same state; the final weights are ``model.safetensors`` with a ``model.json`` card
(:func:`export_weights`, :func:`load_stereo_weights`). See ``docs/training.md``.
"""

from evstereo.runs.checkpoint import checkpoint_path, load_checkpoint, save_checkpoint
from evstereo.train.config import (
    DataConfig,
    InitConfig,
    OptimizerConfig,
    SupervisedConfig,
    TrainConfig,
    load_train_config,
)
from evstereo.train.export import export_weights, load_stereo_weights, save_stereo_weights
from evstereo.train.loop import TrainResult, evaluate, train

__all__ = [
    "DataConfig",
    "InitConfig",
    "OptimizerConfig",
    "SupervisedConfig",
    "TrainConfig",
    "TrainResult",
    "checkpoint_path",
    "evaluate",
    "export_weights",
    "load_checkpoint",
    "load_stereo_weights",
    "load_train_config",
    "save_checkpoint",
    "save_stereo_weights",
    "train",
]
