"""The training loop, top to bottom: config, distributed set-up, data, model (fresh or resumed),
optimizer, loop; then the final weights.

Steps are counted from 1: "step k" is the k-th optimizer step, and the loss weight schedule sees
the 0-based index ``k - 1``. A checkpoint taken after step k resumes at step k + 1 with the same
weights, optimizer and scheduler state, RNG states and data position, so a resumed run ends
bit-for-bit where an uninterrupted one does (on deterministic CPU ops).
"""

from __future__ import annotations

import dataclasses
import random
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from evstereo.config import from_dict, save_config, to_dict
from evstereo.data.synthetic import HISTORY_KEY
from evstereo.errors import ConfigError, TrainingError
from evstereo.eval import predict_frames, score_frames
from evstereo.inputs import ModelInputs, RightInput
from evstereo.losses import SelfSupervisedLoss
from evstereo.pipeline import StereoPipeline
from evstereo.recon.weights import save_weights
from evstereo.runs.checkpoint import (
    capture_rng_state,
    checkpoint_path,
    git_revision,
    load_checkpoint,
    restore_rng_state,
    save_checkpoint,
)
from evstereo.runs.distributed import (
    DistContext,
    any_true,
    average_gradients,
    barrier,
    check_replicas,
    gather_objects,
    setup_distributed,
    teardown_distributed,
    wrap_ddp,
)
from evstereo.runs.logging import MetricsLogger, TrainProgress, truncate_metrics
from evstereo.stereo import StereoNet, build
from evstereo.stereo.weights import RECON_WEIGHTS_NAME, WEIGHTS_NAME, save_stereo_weights
from evstereo.train import stereo_steps
from evstereo.train.config import DataConfig, TrainConfig, resume_config, with_model
from evstereo.train.data import (
    VAL_SEED_OFFSET,
    GeneratedSamples,
    MixedSamples,
    StepSampler,
    TrainSamples,
    make_train_loader,
    make_val_loader,
)
from evstereo.train.model import inherited_reconstructor, initial_model
from evstereo.train.optim import bad_gradients, build_optimizer, grad_norm


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` returns (on every rank; files are written by rank 0).

    Attributes:
        run_dir: the run folder.
        steps: steps completed.
        resumed_from: the checkpoint's step, or ``None`` for a fresh start.
        last_terms: the loss terms of the last step (floats).
        metrics: the last evaluation's figures (empty without ``data.val_dir``).
        weights: ``model.safetensors`` path.
        config: the resolved config.
        net: the trained net (this rank's replica, not wrapped in DDP).
    """

    run_dir: Path
    steps: int
    resumed_from: int | None
    last_terms: dict[str, float]
    metrics: dict[str, float]
    weights: Path
    config: TrainConfig = field(repr=False)
    net: StereoNet = field(repr=False, default=None)


def _seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002 (the legacy global RNG, for third-party code)
    torch.manual_seed(seed)


def _describe(terms: dict[str, torch.Tensor]) -> str:
    return ", ".join(f"{k}={float(v.detach()):.6g}" for k, v in terms.items())


def loss_view_of(
    data: DataConfig, *, left_channels: int, device: torch.device
) -> RightInput | None:
    """The frozen reconstructor of ``data.loss_recon`` as a front end (None without one)."""
    if data.loss_recon is None:
        return None
    inputs = ModelInputs(
        left_channels=left_channels,
        right="recon",
        num_bins=data.num_bins,
        window_ms=data.window_ms,
        recon=data.loss_recon,
        recon_history=data.loss_recon_history,
    )
    return RightInput(inputs, device=device)


def loss_image(view: RightInput, batch: dict[str, Any]) -> torch.Tensor:
    """``(N, 1, H, W)`` the losses' reconstruction of the batch's right voxel grids (after
    their history windows), without gradients."""
    with torch.no_grad():
        return view.right_from_voxel(batch["right_voxel"], history=batch.get(HISTORY_KEY))


def evaluate(
    net: StereoNet, loader: Any, right_input: RightInput, max_disp_px: float
) -> dict[str, float]:
    """EPE and bad-pixel rates of ``net`` over a validation loader (full frames, no grad):
    the evaluation loop of :func:`evstereo.eval.evaluate_stereo` on the net with its front
    end."""
    was_training = net.training
    right_input.train(False)
    matcher = StereoPipeline(
        net,
        right_input.inputs,
        device=right_input.device,
        reconstructor=right_input.reconstructor,
    )
    try:
        overall = score_frames(predict_frames(matcher, loader), max_disp_px=max_disp_px)["overall"]
    finally:
        net.train(was_training)
        right_input.train(was_training)
    return {k: float(overall[k]) for k in ("epe", "bad1", "bad3", "bad5", "d1", "n_valid")}


def train(
    config: TrainConfig | None,
    *,
    run_dir: str | Path | None = None,
    resume: bool | None = None,
    command: str | None = None,
) -> TrainResult:
    """Run (or continue) a training run.

    Args:
        config: the run's config; may be ``None`` when resuming (the checkpoint's is used).
        run_dir: the run folder (default ``config.run_dir()``).
        resume: ``None`` resumes when the run folder holds a checkpoint; ``True`` requires one;
            ``False`` refuses to overwrite one.
        command: the command line recorded in the model card (default ``sys.argv``).

    Returns:
        A :class:`TrainResult`.

    Raises:
        ConfigError: bad or inconsistent config, data that does not fit, a resume conflict.
        TrainingError: a non-finite loss or gradient (names the step and the terms; the last
            checkpoint is left as it was), an unreadable checkpoint.
        WeightsError: reconstruction weights that are not shipped.
    """
    # -- config ---------------------------------------------------------------------------
    if run_dir is None:
        if config is None:
            raise ConfigError("give a config or a run folder to resume")
        run_dir = config.run_dir()
    run_dir = Path(run_dir)
    ckpt_file = checkpoint_path(run_dir)
    has_checkpoint = ckpt_file.is_file()
    if resume is True and not has_checkpoint:
        raise TrainingError(f"--resume was asked for, but {run_dir} holds no {ckpt_file.name}")
    if resume is False and has_checkpoint:
        raise TrainingError(f"{run_dir} already holds a checkpoint; resume it or use another --out")
    if config is None and not has_checkpoint:
        raise ConfigError(f"no config given and {run_dir} holds no checkpoint to resume")
    command = command if command is not None else shlex.join(sys.argv)
    checkpoint = load_checkpoint(ckpt_file) if has_checkpoint else None
    if checkpoint is not None:
        saved = from_dict(TrainConfig, checkpoint["config"], where=f"{ckpt_file} config")
        config = resume_config(saved, config)
    assert config is not None
    config = dataclasses.replace(config, out_dir=run_dir)  # the folder the run really uses
    # -- distributed set-up ---------------------------------------------------------------
    ctx = setup_distributed(config.device)
    threads = torch.get_num_threads()
    try:
        return _run(config, run_dir, checkpoint, command, ctx)
    finally:
        torch.set_num_threads(threads)  # config.threads holds for the run only
        teardown_distributed(ctx)


def _run(
    config: TrainConfig,
    run_dir: Path,
    checkpoint: dict[str, Any] | None,
    command: str,
    ctx: DistContext,
) -> TrainResult:
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    device = ctx.device
    _seed_everything(config.seed + ctx.rank)
    # -- model, fresh or resumed ----------------------------------------------------------
    if checkpoint is not None:
        net = build(config.model)
        net.load_state_dict(checkpoint["model"])
        init_card = checkpoint.get("init")
        start = int(checkpoint["step"])
    else:
        net, model_cfg, report = initial_model(config)
        init_card = report.as_card()
        config = with_model(config, model_cfg)
        inherited = inherited_reconstructor(config)
        if inherited is not None:  # keep the reconstructor the source net was tuned with
            data = dataclasses.replace(config.data, recon_weights=inherited.resolve())
            config = dataclasses.replace(config, data=data)
        start = 0
    net.to(device).train()
    model_cfg = config.model
    # -- data -----------------------------------------------------------------------------
    supervised = config.mode == "supervised"
    data = config.data
    left_channels = model_cfg.left_modality.channels
    generated = None
    if data.generator is not None:
        generated = GeneratedSamples(
            data,
            left_channels=left_channels,
            with_ground_truth=supervised,
            seed=config.seed,
            length=10_000,
            max_disp_px=model_cfg.max_disp_px,
        )
    if data.train_dir is not None:
        train_set = TrainSamples(
            data.train_dir,
            data,
            left_channels=left_channels,
            with_ground_truth=supervised,
            crop=data.crop,
        )
        if generated is not None:
            train_set = MixedSamples(train_set, generated, data.generator_fraction)
    else:
        train_set = generated
    sampler = StepSampler(
        len(train_set),
        data.batch_size,
        seed=config.seed,
        rank=ctx.rank,
        world_size=ctx.world_size,
        start_batch=start,
    )
    if checkpoint is not None:
        saved_sampler = checkpoint["sampler"]
        if saved_sampler.get("world_size") != ctx.world_size:
            raise TrainingError(
                f"the checkpoint was written by {saved_sampler.get('world_size')} process(es); "
                f"resume it with as many (now {ctx.world_size}) to continue the same batches"
            )
    loader = make_train_loader(
        train_set, sampler, workers=data.workers, pin_memory=device.type == "cuda"
    )
    val_loader = None
    if data.val_dir is not None and ctx.is_main:
        val_set = TrainSamples(
            data.val_dir,
            data,
            left_channels=left_channels,
            with_ground_truth=True,
            crop=None,
            subset=False,
        )
        val_loader = make_val_loader(
            val_set, batch_size=data.batch_size, limit=data.val_max_samples
        )
    elif data.generator is not None and data.generator_val_samples and ctx.is_main:
        val_set = GeneratedSamples(
            data,
            left_channels=left_channels,
            with_ground_truth=True,
            seed=config.seed + VAL_SEED_OFFSET,
            length=data.generator_val_samples,
            max_disp_px=model_cfg.max_disp_px,
        )
        val_loader = make_val_loader(val_set, batch_size=data.batch_size, limit=None)
    right_input = RightInput.from_config(data, left_channels=left_channels, device=device)
    loss_view = loss_view_of(data, left_channels=left_channels, device=device)
    recon_net = right_input.trainable
    if recon_net is not None and checkpoint is not None:
        if "reconstructor" not in checkpoint:
            raise TrainingError(
                "data.recon_trainable is set, but the checkpoint holds no reconstructor weights"
            )
        recon_net.load_state_dict(checkpoint["reconstructor"])
    # what the optimizer updates: the stereo net, and a trainable reconstructor beside it
    trained: nn.Module = (
        net if recon_net is None else nn.ModuleDict({"stereo": net, "recon": recon_net})
    )
    # -- optimizer --------------------------------------------------------------------------
    opt = config.optimizer
    optimizer, scheduler = build_optimizer(net, opt, config.steps, recon=recon_net)
    metrics: dict[str, float] = {}
    if checkpoint is not None:
        optimizer.load_state_dict(checkpoint["optimizer"])
        scheduler.load_state_dict(checkpoint["scheduler"])
        states = checkpoint["rng"]
        restore_rng_state(states[ctx.rank] if ctx.rank < len(states) else states[0])
        metrics = dict(checkpoint.get("metrics") or {})
    caller = stereo_steps.StereoCaller(net)
    model: nn.Module = caller
    hinter = None
    if config.guidance is not None:
        from evstereo.eval.guided import hint_matcher

        hints = config.guidance
        hinter = hint_matcher(model_cfg.max_disp_px, hints.hint_block_px, hints.hint_uniqueness)
    if ctx.distributed:
        model = wrap_ddp(model, device, config.find_unused_parameters)
    loss_fn = SelfSupervisedLoss(config.loss)
    left_kind, right_kind = model_cfg.left_modality.kind, model_cfg.right_modality.kind
    # -- logging ----------------------------------------------------------------------------
    if ctx.is_main:
        run_dir.mkdir(parents=True, exist_ok=True)
        save_config(config, run_dir / "config.yaml")
        if checkpoint is not None:
            truncate_metrics(run_dir / "metrics.jsonl", start)
    tb_dir = (config.log_dir or run_dir / "tensorboard") if config.tensorboard else None
    resume_step = start if checkpoint is not None else None
    logger = MetricsLogger(
        run_dir, tensorboard_dir=tb_dir, enabled=ctx.is_main, resume_step=resume_step
    )

    def write_checkpoint(step: int) -> None:
        if ctx.distributed:
            check_replicas(trained, ctx, step)
        rng = gather_objects(capture_rng_state(), ctx)
        extra = {} if recon_net is None else {"reconstructor": recon_net.state_dict()}
        if ctx.is_main:
            save_checkpoint(
                checkpoint_path(run_dir),
                {
                    "step": step,
                    "model": net.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "scheduler": scheduler.state_dict(),
                    "rng": rng,
                    "sampler": sampler.state_dict(step),
                    "config": to_dict(config),
                    "git_revision": git_revision(),
                    "metrics": metrics,
                    "init": init_card,
                    **extra,
                },
            )
        barrier(ctx)

    # -- loop ---------------------------------------------------------------------------------
    last_terms: dict[str, float] = {}
    batches = iter(loader)
    t_last = time.perf_counter()
    description = f"{config.mode} {config.name}"
    with TrainProgress(
        config.steps, start, description=description, enabled=config.progress and ctx.is_main
    ) as progress:
        for step in range(start + 1, config.steps + 1):
            batch = next(batches)
            left, right = right_input(batch)
            if hinter is not None:
                caller.guide(left, right, stereo_steps.step_hints(
                    batch, hinter, config.guidance, left.device))  # fmt: skip
            if supervised:
                terms = stereo_steps.supervised_step(
                    model, left, right, batch, config.supervised, max_disp_px=model_cfg.max_disp_px
                )
            else:
                terms = stereo_steps.self_supervised_step(
                    model,
                    left,
                    right,
                    batch,
                    loss_fn,
                    step=step - 1,
                    left_kind=left_kind,
                    right_kind=right_kind,
                    loss_right=None if loss_view is None else loss_image(loss_view, batch),
                )
            total = terms["total"]
            if any_true(not bool(torch.isfinite(total.detach())), ctx):
                raise TrainingError(
                    f"non-finite loss at step {step} of {config.steps} ({_describe(terms)}); "
                    f"stopped before the update, the last checkpoint in {run_dir} is untouched"
                )
            optimizer.zero_grad(set_to_none=True)
            total.backward()
            if recon_net is not None:
                average_gradients(recon_net, ctx)
            norm = grad_norm(trained, opt.grad_clip)
            if any_true(not bool(torch.isfinite(norm)), ctx):
                bad = bad_gradients(trained)
                raise TrainingError(
                    f"non-finite gradient at step {step} of {config.steps} in "
                    f"{len(bad)} parameter(s) {bad[:4]} (loss terms {_describe(terms)}); "
                    f"stopped before the update, the last checkpoint in {run_dir} is untouched"
                )
            optimizer.step()
            scheduler.step()
            last_terms = {k: float(v.detach()) for k, v in terms.items()}
            rate = progress.advance(last_terms["total"])
            if step % config.log_every == 0 or step == config.steps:
                now = time.perf_counter()
                logger.log(
                    step,
                    "train",
                    {
                        **last_terms,
                        "grad_norm": float(norm),
                        "lr": optimizer.param_groups[0]["lr"],
                        "steps_per_s": rate,
                        "seconds": now - t_last,
                    },
                )
                t_last = now
            eval_now = config.eval_every and step % config.eval_every == 0
            if val_loader is not None and (eval_now or step == config.steps):
                metrics = evaluate(net, val_loader, right_input, model_cfg.max_disp_px)
                logger.log(step, "val", metrics)
            if step % config.checkpoint_every == 0 or step == config.steps:
                write_checkpoint(step)
            elif ctx.distributed and step == start + 1:
                check_replicas(trained, ctx, step)
    logger.close()
    # -- final weights ------------------------------------------------------------------------
    weights = run_dir / WEIGHTS_NAME
    if ctx.is_main:
        card = _card(config, command, metrics, last_terms, init_card)
        if recon_net is not None:
            _save_reconstructor(recon_net, run_dir / RECON_WEIGHTS_NAME, card)
            card["data"]["recon_weights"] = RECON_WEIGHTS_NAME  # beside the card
        save_stereo_weights(net, weights, card)
    barrier(ctx)
    return TrainResult(
        run_dir=run_dir,
        steps=config.steps,
        resumed_from=start if checkpoint is not None else None,
        last_terms=last_terms,
        metrics=metrics,
        weights=weights,
        config=config,
        net=net,
    )


def _card(
    config: TrainConfig,
    command: str,
    metrics: dict[str, float],
    last_terms: dict[str, float],
    init_card: dict[str, Any] | None,
) -> dict[str, Any]:
    data = config.data
    return {
        "name": config.name,
        "command": command,
        "mode": config.mode,
        "data": {
            "train_dir": None if data.train_dir is None else str(data.train_dir),
            "generator": data.generator,
            "val_dir": None if data.val_dir is None else str(data.val_dir),
            "right_input": data.right_input,
            "recon": data.recon if data.right_input == "recon" else None,
            "recon_pretrained": data.recon_pretrained,
            "recon_weights": None
            if data.recon_weights is None
            else str(Path(data.recon_weights).resolve()),
            "recon_trainable": data.recon_trainable,
            "left_frame": data.left_frame,
            "num_bins": data.num_bins,
            "window_ms": data.window_ms,
            "recon_history": data.recon_history,
            "crop": None if data.crop is None else list(data.crop),
        },
        "seed": config.seed,
        "steps": config.steps,
        "metrics": {"val": metrics, "train_last_step": last_terms},
        "init_from": init_card,
        "git_revision": git_revision(),
        "train_config": to_dict(config),
    }


def _save_reconstructor(recon_net: nn.Module, path: Path, card: dict[str, Any]) -> None:
    """The fine-tuned reconstructor's tensors and card (``recon.safetensors`` of the run)."""
    recon_card = {
        "command": card["command"],
        "data": dict(card["data"]),
        "seed": card["seed"],
        "metrics": card["metrics"],
        "fine_tuned_with": f"stereo run {card['name']} ({card['mode']}, {card['steps']} steps)",
    }
    save_weights(recon_net, recon_net.config, path, recon_card)
