"""``evstereo train``: supervised pre-training or self-supervised fine-tuning of a stereo net."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app, command_line


@app.command("train")
def train(
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="A training config, e.g. configs/train/smoke-supervised.yaml (optional with "
            "--resume: the checkpoint's config is used).",
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Run folder (default: the config's out_dir or runs/<name>)."),
    ] = None,
    overrides: Annotated[
        list[str] | None,
        typer.Option("--set", help="Config override key=value (repeatable), e.g. --set steps=50."),
    ] = None,
    resume: Annotated[
        bool,
        typer.Option(
            "--resume",
            help="Continue from the run folder's checkpoint (required to exist). Without the "
            "flag a run folder with a checkpoint is resumed too.",
        ),
    ] = False,
) -> None:
    """Train a stereo net; writes checkpoint.pt, metrics.jsonl, model.safetensors + model.json.

    Launch on several GPUs (or CPU processes) with
    `torchrun --nproc_per_node K -m evstereo.train --config ...`.
    """

    from evstereo.errors import ConfigError
    from evstereo.fileio import check_output_folder
    from evstereo.train import load_train_config
    from evstereo.train import train as run_training

    if out is not None:
        check_output_folder(out)
    if config is None and not resume:
        raise ConfigError("give --config (or --resume with --out to continue a run)")
    if config is None and overrides:
        raise ConfigError("--set needs --config (a resumed run keeps its checkpoint's config)")
    cfg = load_train_config(config, tuple(overrides or ())) if config is not None else None
    if cfg is None and out is None:
        raise ConfigError("--resume without --config needs --out, the run folder")
    command = command_line()
    result = run_training(cfg, run_dir=out, resume=True if resume else None, command=command)
    parts = [f"{result.steps} steps", f"weights {result.weights}"]
    if result.resumed_from is not None:
        parts.insert(0, f"resumed at step {result.resumed_from}")
    if result.last_terms:
        parts.append(f"last loss {result.last_terms['total']:.4f}")
    if result.metrics:
        parts.append(f"val EPE {result.metrics['epe']:.3f}")
    typer.echo("; ".join(parts))
