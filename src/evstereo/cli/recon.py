"""``evstereo train-recon``, ``evstereo reconstruct`` and ``evstereo eval recon``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app, command_line, eval_app

PrecisionOption = Annotated[
    str,
    typer.Option(
        "--precision",
        help="float32, or bfloat16 (learned nets; several times faster on CPUs with AVX-512 "
        "BF16 or AMX).",
    ),
]
"""The ``--precision`` option of ``eval recon`` and ``reconstruct``."""


@app.command("train-recon")
def train_recon(
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="A config such as configs/recon/train-firenet.yaml (optional with --resume).",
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
        bool, typer.Option("--resume", help="Continue from the run folder's checkpoint.")
    ] = False,
) -> None:
    """Train E2VID or FireNet on synthetic sequences.

    Events in, sharp right frames as targets; writes checkpoint.pt, metrics.jsonl, tb/,
    model.safetensors + model.json.
    """

    from evstereo.errors import ConfigError
    from evstereo.recon.training import load_train_config
    from evstereo.recon.training import train_recon as run

    if config is None and not resume:
        raise ConfigError("give --config (or --resume with --out to continue a run)")
    if config is None and overrides:
        raise ConfigError("--set needs --config")
    cfg = load_train_config(config, tuple(overrides or ())) if config is not None else None
    command = command_line()
    result = run(cfg, run_dir=out, resume=resume, command=command)
    parts = [f"{result.steps} steps", f"run {result.run_dir}"]
    if result.resumed_from is not None:
        parts.insert(0, f"resumed at step {result.resumed_from}")
    if result.last_loss is not None:
        parts.append(f"last loss {result.last_loss:.4f}")
    if result.metrics:
        parts.append(f"val SSIM {result.metrics['ssim']:.3f}")
    if result.weights is not None:
        parts.append(f"weights {result.weights}")
    typer.echo("; ".join(parts))


@eval_app.command("recon")
def eval_recon(
    model: Annotated[
        str, typer.Option("--model", help="filter, firenet, e2vid or a .safetensors file.")
    ],
    data: Annotated[
        list[Path],
        typer.Option("--data", help="A synthetic data set folder (repeatable)."),
    ],
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Write the summary here (JSON).")
    ] = None,
    window_ms: Annotated[
        float | None,
        typer.Option(
            "--window-ms",
            help="Reconstruct every frame from a fresh state with the events of this many ms "
            "before it (default: the whole stream, recurrently).",
        ),
    ] = None,
    history: Annotated[
        int,
        typer.Option(
            "--history",
            help="With --window-ms: step through this many earlier windows of that length "
            "before each frame's own (the stereo trainer's data.recon_history).",
        ),
    ] = 0,
    max_sequences: Annotated[
        int | None, typer.Option("--max-sequences", help="At most this many per folder.")
    ] = None,
    precision: PrecisionOption = "float32",
) -> None:
    """Score a reconstructor against ground-truth gray frames (SSIM, MSE).

    Plain and after a per-frame affine fit, on the right gray frames of synthetic sequences.
    """
    import json

    from evstereo.fileio import check_output_paths, write_text_atomic
    from evstereo.recon.evaluate import evaluate

    check_output_paths(json_out)
    summary = evaluate(
        model,
        [str(d) for d in data],
        window_ms=window_ms,
        history=history,
        max_sequences=max_sequences,
        progress=True,
        precision=precision,
    )
    if json_out is not None:
        write_text_atomic(json_out, json.dumps(summary, indent=2) + "\n")
    typer.echo(
        f"{summary['model']}: SSIM {summary['ssim']:.4f}, MSE {summary['mse']:.5f} "
        f"(affine fit: SSIM {summary['ssim_affine']:.4f}, MSE {summary['mse_affine']:.5f}) "
        f"over {summary['frames']} frames of {summary['sequences']} sequences"
    )


@app.command("reconstruct")
def reconstruct(
    events_path: Annotated[Path, typer.Argument(help="Any event file evstereo can read.")],
    out: Annotated[Path, typer.Option("--out", help="Output folder for the PNG frames.")],
    model: Annotated[
        str, typer.Option("--model", help="filter, firenet, e2vid or a .safetensors file.")
    ] = "firenet",
    fps: Annotated[
        float | None, typer.Option("--fps", help="Frames per second (default 50).")
    ] = None,
    window_ms: Annotated[
        float | None, typer.Option("--window-ms", help="Frame interval in ms instead of --fps.")
    ] = None,
    height: Annotated[int | None, typer.Option("--height", help="Sensor height.")] = None,
    width: Annotated[int | None, typer.Option("--width", help="Sensor width.")] = None,
    sheet_frames: Annotated[
        int, typer.Option("--sheet-frames", help="Frames on the contact sheet.")
    ] = 12,
    precision: PrecisionOption = "float32",
) -> None:
    """Reconstruct intensity frames from events: frame_000000.png, ... and contact_sheet.png."""
    from evstereo.fileio import check_output_folder
    from evstereo.recon.video import reconstruct_file

    check_output_folder(out)
    result = reconstruct_file(
        events_path,
        out,
        model=model,
        fps=fps,
        window_ms=window_ms,
        height=height,
        width=width,
        sheet_frames=sheet_frames,
        progress=True,
        precision=precision,
    )
    typer.echo(
        f"{result.frames} frames ({result.height}x{result.width}, {result.model}) written to "
        f"{out}; contact sheet {result.contact_sheet}"
    )
