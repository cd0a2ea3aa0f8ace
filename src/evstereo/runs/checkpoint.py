"""Training checkpoints: everything a run needs to continue to the same state.

A checkpoint is one ``torch.save`` of a dict of tensors and plain data (no pickled objects, so
it loads with ``weights_only=True``):

=================  =============================================================================
key                content
=================  =============================================================================
format, version    ``"evstereo-train-checkpoint"``, 1
step               optimizer steps done
model              the net's ``state_dict`` (unwrapped from DDP)
optimizer          ``optimizer.state_dict()``
scheduler          ``scheduler.state_dict()``
rng                per rank: ``python`` (``random.getstate()``), ``numpy`` (the legacy global
                   state, key as an int64 tensor), ``torch`` (CPU ``ByteTensor``), ``cuda``
                   (one per device, or absent)
sampler            the data sampler's position and seed (:meth:`StepSampler.state_dict`)
config             the resolved :class:`~evstereo.train.config.TrainConfig` as plain data
git_revision       ``git rev-parse HEAD`` of the source tree (``-dirty`` when modified), or None
metrics            the last evaluation's figures (may be empty)
=================  =============================================================================

It is written through :func:`evstereo.fileio.atomic_path`, so a crash while saving leaves the
previous checkpoint whole; the temporary ``.checkpoint.pt.*.part`` files that a killed run
leaves behind are removed at the next save.
"""

from __future__ import annotations

import functools
import random
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import torch

from evstereo.errors import TrainingError
from evstereo.fileio import atomic_path, remove_stale_parts

CHECKPOINT_FORMAT = "evstereo-train-checkpoint"
CHECKPOINT_VERSION = 1
CHECKPOINT_NAME = "checkpoint.pt"


def checkpoint_path(run_dir: str | Path) -> Path:
    """The checkpoint file of a run folder."""
    return Path(run_dir) / CHECKPOINT_NAME


def capture_rng_state() -> dict[str, Any]:
    """The global RNG states of python, numpy and torch (and CUDA when present), as tensors and
    plain data."""
    # the legacy global state: saved for any code (ours draws from seeded Generators) using it
    name, key, pos, has_gauss, cached = np.random.get_state(legacy=True)  # noqa: NPY002
    state: dict[str, Any] = {
        "python": random.getstate(),
        "numpy": {
            "name": str(name),
            "key": torch.from_numpy(np.asarray(key, dtype=np.int64)),
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached_gaussian": float(cached),
        },
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng_state(state: dict[str, Any]) -> None:
    """Set the global RNGs from :func:`capture_rng_state`'s result."""
    python = state["python"]
    random.setstate((python[0], tuple(python[1]), python[2]))
    n = state["numpy"]
    key = n["key"].numpy().astype(np.uint32)
    np.random.set_state((n["name"], key, n["pos"], n["has_gauss"], n["cached_gaussian"]))  # noqa: NPY002
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


@functools.lru_cache(maxsize=1)
def git_revision() -> str | None:
    """``HEAD`` of the git tree holding this source file, ``-dirty`` appended when the tree has
    changes; ``None`` outside git (or without git)."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10
        )
        if head.returncode != 0:
            return None
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=20,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    revision = head.stdout.strip()
    if status.returncode == 0 and status.stdout.strip():
        revision += "-dirty"
    return revision


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> Path:
    """Write ``state`` (with ``format`` and ``version`` added) atomically to ``path``; first
    remove the temporaries of earlier saves that were killed (only rank 0 saves)."""
    remove_stale_parts(path)
    payload = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **state}
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return Path(path)


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint` (``weights_only=True``).

    Raises:
        TrainingError: the file is missing, unreadable, or not an evstereo checkpoint.
    """
    path = Path(path)
    if not path.is_file():
        raise TrainingError(f"checkpoint {path} does not exist")
    try:
        state = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # torch raises many types for a corrupt or foreign file
        raise TrainingError(f"checkpoint {path} cannot be read: {exc}") from exc
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise TrainingError(f"{path} is not an evstereo training checkpoint")
    if state.get("version") != CHECKPOINT_VERSION:
        raise TrainingError(
            f"checkpoint {path} has version {state.get('version')}, this evstereo reads "
            f"version {CHECKPOINT_VERSION}"
        )
    for key in ("step", "model", "optimizer", "scheduler", "rng", "sampler", "config"):
        if key not in state:
            raise TrainingError(f"checkpoint {path} lacks '{key}'")
    return state
