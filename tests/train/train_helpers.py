"""Tiny run configs of the training tests (their fixtures are in ``conftest.py`` files)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from evstereo.config import from_dict
from evstereo.train import TrainConfig

os.environ.setdefault("EVSTEREO_NO_PROGRESS", "1")


def tiny_model(right_kind: str = "image", right_channels: int = 1, **changes: Any) -> dict:
    """A StereoConfig mapping of a net of about 28k parameters (max_disp 16, widths 8)."""
    model = {
        "name": "aanet",
        "max_disp_px": 16,
        "feature_sharing": "shared",
        "left_modality": {"kind": "image", "channels": 1},
        "right_modality": {"kind": right_kind, "channels": right_channels},
        "scales": [4, 8, 16],
        "stem_width": 8,
        "widths": [8, 8, 8],
        "feature_width": 8,
        "refinement_scales": [2, 1],
        "refinement_width": 8,
        "aanet": {"num_fusions": 1, "num_deformable": 0},
    }
    model.update(changes)
    return model


def tiny_config(data_dir: Path, out_dir: Path, **changes: Any) -> TrainConfig:
    """A supervised gray-gray run of 4 steps on ``data_dir`` (batch 2, 32x32 crops)."""
    base: dict[str, Any] = {
        "name": "tiny",
        "mode": "supervised",
        "data": {
            "train_dir": str(data_dir),
            "right_input": "gray",
            "crop": [32, 32],
            "batch_size": 2,
        },
        "model": tiny_model(),
        "optimizer": {"lr": 1e-3},
        "steps": 4,
        "checkpoint_every": 2,
        "log_every": 1,
        "seed": 7,
        "device": "cpu",
        "threads": 1,  # tiny nets on a loaded 2-core machine: 1 thread is ~20x faster
        "tensorboard": False,
        "progress": False,
        "out_dir": str(out_dir),
    }
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict) and key != "model":
            base[key] = {**base[key], **value}
        else:
            base[key] = value
    return from_dict(TrainConfig, base)
