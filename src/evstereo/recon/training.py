"""Supervised training of the reconstruction nets (E2VID, FireNet) on synthetic sequences.

The loop, top to bottom: config, data (:class:`~evstereo.recon.data.ClipSampler`), model from
scratch or from the run's checkpoint, Adam and a cosine schedule, then steps. One *step* is one
truncated-BPTT chunk: ``chunk_length`` frames run through the net from the carried recurrent
state, the loss (L1 + SSIM + temporal consistency, :func:`evstereo.recon.losses.
reconstruction_loss`) is back-propagated, Adam steps, and the state is detached. A clip of
``chunk_length * chunks_per_clip`` frames starts from the initial state; checkpoints fall on
clip boundaries (``checkpoint_every`` is a multiple of ``chunks_per_clip``), so a checkpoint
holds no recurrent state and resuming continues to the same bytes.

A run folder holds ``config.yaml``, ``checkpoint.pt`` (:mod:`evstereo.runs.checkpoint`),
``metrics.jsonl`` and ``tb/`` (TensorBoard, :class:`evstereo.runs.logging.MetricsLogger`), and
at the end ``model.safetensors`` + ``model.json`` (:func:`evstereo.recon.weights.save_weights`);
``export`` writes a second copy (the shipped weights) with the same card.
"""

from __future__ import annotations

import dataclasses
import math
import random
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from evstereo.config import from_dict, load_config, save_config, to_dict
from evstereo.errors import ConfigError, TrainingError
from evstereo.recon.base import NetReconstructor
from evstereo.recon.data import ClipSampler, ClipSpec, load_sequences
from evstereo.recon.evaluate import evaluate_sequences
from evstereo.recon.losses import reconstruction_loss
from evstereo.recon.registry import build_net, config_from_dict, load_recon_config
from evstereo.recon.weights import save_weights
from evstereo.runs.checkpoint import (
    capture_rng_state,
    checkpoint_path,
    git_revision,
    load_checkpoint,
    restore_rng_state,
    save_checkpoint,
)
from evstereo.runs.logging import MetricsLogger, TrainProgress, truncate_metrics


@dataclass(frozen=True)
class ReconTrainConfig:
    """A reconstruction training run (``configs/recon/train-*.yaml``).

    Attributes:
        name: the run's name.
        model: a model config under ``configs/recon/`` (its ``arch`` picks the net).
        model_overrides: ``key=value`` changes to that config (e.g. ``base_channels=8``).
        train_dirs: folders written by ``evstereo simulate``, concatenated.
        val_dir: a folder for the periodic and final evaluation, or None.
        val_max_sequences: evaluate on at most this many of its sequences.
        crop: ``(height, width)`` random training crop (E2VID needs multiples of 8).
        frame_strides: frame strides drawn per clip (event windows of 1, 2, ... intervals).
        hflip, vflip: random flips.
        voxel_scale: range of a random global factor on the voxel grid.
        polarity_imbalance: random ON/OFF scale imbalance (see :class:`ClipSpec`).
        batch_size: clips per step.
        chunk_length: frames per truncated-BPTT chunk ``L``.
        chunks_per_clip: chunks per clip (the state is carried across them, detached).
        steps: optimizer steps (chunks) in all.
        lr: Adam learning rate; ``lr_min_fraction``: the cosine schedule's floor (of ``lr``).
        weight_decay: Adam weight decay.
        grad_clip: gradient-norm clip, or 0 for none.
        l1_weight, ssim_weight, temporal_weight: loss weights.
        checkpoint_every: steps between checkpoints (a multiple of ``chunks_per_clip``).
        log_every: steps between ``train`` lines of ``metrics.jsonl``.
        val_every: steps between evaluations (0: only at the end).
        seed: the run's seed (weights and clips).
        threads: ``torch.set_num_threads`` for the run (0 leaves it).
        max_minutes: stop (checkpoint and export) after this wall time, or None.
        out_dir: default run folder.
        export: also write the final weights here (``.safetensors``), or None.
    """

    name: str = "recon"
    model: str = "configs/recon/firenet.yaml"
    model_overrides: tuple[str, ...] = ()
    train_dirs: tuple[str, ...] = ()
    val_dir: str | None = None
    val_max_sequences: int | None = 4
    crop: tuple[int, int] | None = (96, 128)
    frame_strides: tuple[int, ...] = (1, 2)
    hflip: bool = True
    vflip: bool = True
    voxel_scale: tuple[float, float] = (0.7, 1.3)
    polarity_imbalance: float = 0.2
    batch_size: int = 4
    chunk_length: int = 5
    chunks_per_clip: int = 2
    steps: int = 1000
    lr: float = 1e-3
    lr_min_fraction: float = 0.1
    weight_decay: float = 0.0
    grad_clip: float = 1.0
    l1_weight: float = 1.0
    ssim_weight: float = 1.0
    temporal_weight: float = 0.5
    checkpoint_every: int = 100
    log_every: int = 10
    val_every: int = 0
    seed: int = 0
    threads: int = 2
    max_minutes: float | None = None
    out_dir: str | None = None
    export: str | None = None

    def __post_init__(self) -> None:
        for name in ("batch_size", "chunk_length", "chunks_per_clip", "steps", "log_every"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not self.train_dirs:
            raise ConfigError("train_dirs must name at least one data set folder")
        if self.checkpoint_every < 1 or self.checkpoint_every % self.chunks_per_clip:
            raise ConfigError(
                f"checkpoint_every ({self.checkpoint_every}) must be a positive multiple of "
                f"chunks_per_clip ({self.chunks_per_clip}): checkpoints fall between clips"
            )
        if not self.lr > 0 or not 0 <= self.lr_min_fraction <= 1:
            raise ConfigError(
                f"need lr > 0 and 0 <= lr_min_fraction <= 1, got {self.lr}, {self.lr_min_fraction}"
            )
        if not self.frame_strides or min(self.frame_strides) < 1:
            raise ConfigError(f"frame_strides must be >= 1, got {self.frame_strides}")

    @property
    def clip_frames(self) -> int:
        return self.chunk_length * self.chunks_per_clip


@dataclass
class TrainResult:
    """What :func:`train_recon` returns."""

    run_dir: Path
    steps: int
    resumed_from: int | None
    weights: Path | None
    last_loss: float | None
    metrics: dict[str, Any]


def load_train_config(path: str | Path, overrides: tuple[str, ...] = ()) -> ReconTrainConfig:
    """A :class:`ReconTrainConfig` from YAML with dotted ``key=value`` overrides."""
    return load_config(ReconTrainConfig, path, overrides)


def model_config(cfg: ReconTrainConfig):
    """The architecture config of the run (the model YAML with ``model_overrides``)."""
    arch = load_recon_config(cfg.model, tuple(cfg.model_overrides))
    if arch.arch not in ("e2vid", "firenet"):
        raise ConfigError(f"train-recon trains e2vid or firenet, {cfg.model} is {arch.arch!r}")
    return arch


def _lr_factor(cfg: ReconTrainConfig):
    def factor(step: int) -> float:
        progress = min(step / max(cfg.steps, 1), 1.0)
        return cfg.lr_min_fraction + (1 - cfg.lr_min_fraction) * 0.5 * (
            1 + math.cos(math.pi * progress)
        )

    return factor


def _seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002 (the legacy global RNG, for third-party code)
    torch.manual_seed(seed)


def _chunk_step(net, voxels, targets, state, cfg):
    """Run one chunk ``(N, L, B, h, w)`` from ``state``; the loss terms and the new state."""
    images = []
    for k in range(voxels.shape[1]):
        image, state = net(voxels[:, k], state)
        images.append(image)
    pred = torch.stack(images, dim=1)  # (N, L, 1, h, w)
    terms = reconstruction_loss(
        pred,
        targets,
        l1_weight=cfg.l1_weight,
        ssim_weight=cfg.ssim_weight,
        temporal_weight=cfg.temporal_weight,
    )
    return terms, state


def _detach(state):
    if state is None:
        return None
    if isinstance(state, torch.Tensor):
        return state.detach()
    return tuple(_detach(s) for s in state)


def train_recon(
    cfg: ReconTrainConfig | None,
    *,
    run_dir: str | Path | None = None,
    resume: bool = False,
    command: str = "evstereo train-recon",
    stop_at_step: int | None = None,
    progress: bool = True,
) -> TrainResult:
    """Train a reconstruction net; see the module docstring for the run folder.

    Args:
        cfg: the run's config; None with ``resume`` takes the checkpoint's.
        run_dir: the run folder (default ``cfg.out_dir`` or ``runs/<name>``).
        resume: continue from the folder's checkpoint (it must exist). Without it, a folder
            that holds a checkpoint is an error.
        command: the exact command, recorded in the model card.
        stop_at_step: stop after this many steps (checkpoint, no final weights), for tests
            and interrupted runs.
        progress: show the progress bar (on a terminal).

    Raises:
        TrainingError: a non-finite loss or gradient (the last good checkpoint is kept), a
            missing checkpoint with ``resume``, or an existing one without it.
        ConfigError: a bad config.
    """
    if cfg is None and (not resume or run_dir is None):
        raise ConfigError("give a config, or resume=True with the run folder")
    if run_dir is None:
        run_dir = cfg.out_dir or f"runs/{cfg.name}"
    run_dir = Path(run_dir)
    ckpt_file = checkpoint_path(run_dir)
    state = None
    if resume:
        state = load_checkpoint(ckpt_file)
        saved = from_dict(ReconTrainConfig, state["config"], where="checkpoint config")
        if cfg is not None and dataclasses.replace(cfg, steps=saved.steps, max_minutes=None) != (
            dataclasses.replace(saved, max_minutes=None)
        ):
            raise ConfigError(
                f"the config differs from the checkpoint's in {ckpt_file} beyond steps and "
                "max_minutes; resume without --config, or start a new run folder"
            )
        cfg = cfg if cfg is not None else saved
    elif ckpt_file.exists():
        raise TrainingError(
            f"{run_dir} already holds a checkpoint; pass --resume to continue it or choose "
            "another --out"
        )
    previous_threads = torch.get_num_threads()
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    try:
        return _run(cfg, run_dir, state, command, stop_at_step, progress)
    finally:
        torch.set_num_threads(previous_threads)


def _run(cfg, run_dir: Path, state, command: str, stop_at_step, progress) -> TrainResult:
    """The loop of :func:`train_recon` (threads set, checkpoint state read)."""
    ckpt_file = checkpoint_path(run_dir)
    arch = model_config(cfg)
    if state is not None and "architecture" in state:
        arch = config_from_dict(state["architecture"])
    _seed_everything(cfg.seed)
    net = build_net(arch)
    optimizer = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, _lr_factor(cfg))
    step = 0
    if state is not None:
        net.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        restore_rng_state(state["rng"])
        step = int(state["step"])
        truncate_metrics(run_dir / "metrics.jsonl", step)
    resumed_from = step if state is not None else None

    sequences = load_sequences(list(cfg.train_dirs))
    spec = ClipSpec(
        frames=cfg.clip_frames,
        num_bins=arch.num_bins,
        crop=cfg.crop,
        strides=cfg.frame_strides,
        hflip=cfg.hflip,
        vflip=cfg.vflip,
        voxel_scale=cfg.voxel_scale,
        polarity_imbalance=cfg.polarity_imbalance,
    )
    sampler = ClipSampler(sequences, spec, cfg.seed)
    val_sequences = load_sequences(cfg.val_dir, limit=cfg.val_max_sequences) if cfg.val_dir else []
    run_dir.mkdir(parents=True, exist_ok=True)
    save_config(cfg, run_dir / "config.yaml")
    logger = MetricsLogger(run_dir, tensorboard_dir=run_dir / "tb", resume_step=resumed_from)

    def checkpoint(metrics: dict[str, Any]) -> None:
        save_checkpoint(
            ckpt_file,
            {
                "step": step,
                "model": net.state_dict(),
                "optimizer": optimizer.state_dict(),
                "scheduler": scheduler.state_dict(),
                "rng": capture_rng_state(),
                "sampler": {"seed": cfg.seed, "clips_done": step // cfg.chunks_per_clip},
                "config": to_dict(cfg),
                "architecture": to_dict(arch),
                "git_revision": git_revision(),
                "metrics": metrics,
            },
        )

    last_good = step
    end = cfg.steps if stop_at_step is None else min(cfg.steps, stop_at_step)
    t_start = time.perf_counter()
    metrics: dict[str, Any] = {}
    last_loss = None
    net.train()
    with TrainProgress(cfg.steps, step, description=cfg.name, enabled=progress) as bar:
        rnn_state, voxels, targets = None, None, None
        while step < end:
            chunk = step % cfg.chunks_per_clip
            if chunk == 0:
                voxels, targets = sampler.batch(step // cfg.chunks_per_clip, cfg.batch_size)
                rnn_state = None
            sl = slice(chunk * cfg.chunk_length, (chunk + 1) * cfg.chunk_length)
            terms, rnn_state = _chunk_step(net, voxels[:, sl], targets[:, sl], rnn_state, cfg)
            loss = terms["total"]
            if not torch.isfinite(loss):
                raise TrainingError(
                    f"the loss became {loss.item()} at step {step + 1}; training stopped, the "
                    f"last good checkpoint (step {last_good}) is kept in {ckpt_file}; "
                    "lower lr or raise grad_clip"
                )
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            norm = torch.nn.utils.clip_grad_norm_(
                net.parameters(), cfg.grad_clip if cfg.grad_clip > 0 else float("inf")
            )
            if not torch.isfinite(norm):
                raise TrainingError(
                    f"the gradient norm became {norm.item()} at step {step + 1}; the last good "
                    f"checkpoint (step {last_good}) is kept in {ckpt_file}"
                )
            optimizer.step()
            scheduler.step()
            rnn_state = _detach(rnn_state)
            step += 1
            last_loss = float(loss.item())
            rate = bar.advance(last_loss)
            if step % cfg.log_every == 0:
                logger.log(
                    step,
                    "train",
                    {
                        **{k: float(v.detach()) for k, v in terms.items()},
                        "lr": scheduler.get_last_lr()[0],
                        "grad_norm": float(norm),
                        "steps_per_s": rate,
                    },
                )
            if cfg.val_every and step % cfg.val_every == 0 and val_sequences:
                metrics = _validate(net, arch, val_sequences)
                logger.log(step, "val", {k: metrics[k] for k in ("ssim", "mse", "ssim_affine")})
            timed_out = (
                cfg.max_minutes is not None
                and time.perf_counter() - t_start > 60 * cfg.max_minutes
                and chunk == cfg.chunks_per_clip - 1
            )
            if step % cfg.checkpoint_every == 0 or step == end or timed_out:
                if step % cfg.chunks_per_clip == 0:
                    checkpoint(metrics)
                    last_good = step
            if timed_out:
                break
    weights = None
    if step >= cfg.steps or (cfg.max_minutes is not None and stop_at_step is None):
        if val_sequences:
            metrics = _validate(net, arch, val_sequences)
            logger.log(step, "val", {k: metrics[k] for k in ("ssim", "mse", "ssim_affine")})
        weights = _export(net, arch, cfg, run_dir, command, step, metrics, t_start)
    logger.close()
    return TrainResult(run_dir, step, resumed_from, weights, last_loss, metrics)


def _validate(net, arch, sequences) -> dict[str, Any]:
    rec = NetReconstructor(arch.arch, net)
    try:
        summary = evaluate_sequences(rec, sequences)
    finally:
        net.train()
    return {k: v for k, v in summary.items() if k != "per_sequence"}


def _export(net, arch, cfg, run_dir: Path, command: str, step: int, metrics, t_start) -> Path:
    card = {
        "command": command,
        "data": {
            "train_dirs": list(cfg.train_dirs),
            "val_dir": cfg.val_dir,
            "val_max_sequences": cfg.val_max_sequences,
        },
        "seed": cfg.seed,
        "metrics": metrics,
        "training": {
            "steps": step,
            "session_minutes": round((time.perf_counter() - t_start) / 60, 2),
            "config": to_dict(cfg),
        },
    }
    path, _ = save_weights(net.eval(), arch, run_dir / "model.safetensors", card)
    if cfg.export:
        path, _ = save_weights(net, arch, cfg.export, card)
    return path
