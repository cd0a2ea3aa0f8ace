"""``evstereo eval stereo``: EPE and bad-pixel rates of a model (or SGBM) on a synthetic set."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import command_line, eval_app


@eval_app.command("stereo")
def eval_stereo(
    data: Annotated[Path, typer.Option("--data", help="A folder written by `evstereo simulate`.")],
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the figures (JSON).")],
    model: Annotated[
        str,
        typer.Option(
            "--model",
            help="'default', a shipped model name, a run folder or .safetensors path (any of "
            "them with +guided: guided by SGBM's confident matches), 'sgbm' or 'edge-sgbm'.",
        ),
    ] = "default",
    right: Annotated[
        str | None,
        typer.Option(
            "--right",
            help="SGBM's right input: gray | voxel | recon:<name> (default: a shipped learned "
            "reconstruction, else voxel).",
        ),
    ] = None,
    recon_history: Annotated[
        int,
        typer.Option(
            "--recon-history",
            help="SGBM with --right recon:<name>: earlier event windows the reconstructor "
            "steps through before each frame's own (a model's is in its card).",
        ),
    ] = 0,
    recon_weights: Annotated[
        Path | None,
        typer.Option(
            "--recon-weights",
            help="SGBM with --right recon:<name>: a .safetensors file of that reconstructor "
            "instead of the shipped weights (a model's is in its card).",
        ),
    ] = None,
    max_disp: Annotated[
        float | None,
        typer.Option("--max-disp", help="Leave out ground truth >= this; SGBM's search range."),
    ] = None,
    limit: Annotated[
        int | None, typer.Option("--limit", help="Evaluate N frames spread over the set.")
    ] = None,
    batch_size: Annotated[int, typer.Option("--batch-size", help="Frames per net pass.")] = 4,
    device: Annotated[str, typer.Option("--device", help="cpu or cuda.")] = "cpu",
) -> None:
    """Predict every frame of DATA and write EPE, bad-1/3/5 (valid ground truth only)."""
    import json

    from evstereo.devices import resolve_device
    from evstereo.eval.stereo_eval import evaluate_stereo
    from evstereo.fileio import check_output_path, write_text_atomic

    check_output_path(json_out)
    resolve_device(device)
    result = evaluate_stereo(
        model,
        data,
        max_disp=max_disp,
        limit=limit,
        right=right,
        recon_history=recon_history,
        recon_weights=recon_weights,
        batch_size=batch_size,
        device=device,
    )
    if model == "sgbm":
        typer.echo(
            f"sgbm right input: {result['right_input']} ({result['right_input_note']})", err=True
        )
    result = {"command": command_line(), **result}
    write_text_atomic(json_out, json.dumps(result, indent=2, allow_nan=True) + "\n")
    typer.echo(
        f"{result['model']} on {data} ({result['n_frames']} frames, right {result['right_input']}): "
        f"EPE {result['epe']:.3f} px, bad1 {100 * result['bad1']:.2f}%, "
        f"bad3 {100 * result['bad3']:.2f}%, bad5 {100 * result['bad5']:.2f}% -> {json_out}"
    )


@eval_app.command("real")
def eval_real(
    data: Annotated[
        Path,
        typer.Option(
            "--data", help="A folder of Middlebury scene folders (middlebury2003-cones, ...)."
        ),
    ],
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Where to write the rows (JSON).")
    ] = None,
    models: Annotated[
        str | None,
        typer.Option(
            "--models",
            help="Comma-separated rows: shipped model names or run folders (with +guided: "
            "guided by SGBM's matches), sgbm-voxel, sgbm-recon, edge-sgbm, constant, "
            "sgbm-intensity, pretrain-gray, adapted, adapted+guided (default: all).",
        ),
    ] = None,
    pretrain: Annotated[
        str | None,
        typer.Option(
            "--pretrain",
            help="The intensity-intensity net of the pretrain-gray row (a run folder; "
            "default the shipped pretrain-gray).",
        ),
    ] = None,
    quick: Annotated[
        bool,
        typer.Option("--quick", help="The smaller scale, pan and jitter, clean only (6 cases)."),
    ] = False,
    full: Annotated[
        bool,
        typer.Option(
            "--full", help="Both scales of each scene (48 cases; default 24: the smaller one)."
        ),
    ] = False,
    adapt_model: Annotated[
        str, typer.Option("--adapt-model", help="The model the 'adapted' row adapts.")
    ] = "default",
    adapt_steps: Annotated[
        int, typer.Option("--adapt-steps", help="Steps of each adaptation (at most).")
    ] = 400,
    adapt_minutes: Annotated[
        float, typer.Option("--adapt-minutes", help="Time budget of each adaptation.")
    ] = 10.0,
    device: Annotated[str, typer.Option("--device", help="cpu or cuda.")] = "cpu",
) -> None:
    """Score every model on real left images with right events simulated from the real right
    images (EPE, bad1, bad3, coverage over valid ground truth) and print a summary."""
    import json

    from evstereo.errors import ConfigError
    from evstereo.eval.real_benchmark import BenchmarkGrid, run_real_benchmark, summary
    from evstereo.fileio import write_text_atomic

    names = None if models is None else [m.strip() for m in models.split(",") if m.strip()]
    adapter = None
    if names is None or "adapted" in names or "adapted+guided" in names:
        from evstereo.train.adapt import AdaptConfig, case_adapter

        config = AdaptConfig(steps=adapt_steps, minutes=adapt_minutes, lr=1e-4)
        adapter = case_adapter(adapt_model, config, device=device)
    if quick and full:
        raise ConfigError("--quick and --full exclude each other")
    grid = BenchmarkGrid.quick() if quick else BenchmarkGrid.standard()
    if full:
        grid = BenchmarkGrid(scales=BenchmarkGrid.full().scales, adapt_presets=("clean",))
    result = run_real_benchmark(
        data, models=names, grid=grid, adapter=adapter, device=device, pretrain_model=pretrain
    )
    result = {"command": command_line(), **result}
    if json_out is not None:
        write_text_atomic(json_out, json.dumps(result, indent=2, allow_nan=True) + "\n")
    typer.echo(f"{len(result['cases'])} cases in {result['seconds']:.0f} s; mean over cases:")
    for row in summary(result["rows"]):
        typer.echo(
            f"  {row['model']:<16} EPE {row['epe']:6.3f} px  bad1 {100 * row['bad1']:5.1f}%  "
            f"bad3 {100 * row['bad3']:5.1f}%  coverage {100 * row['coverage']:5.1f}%  "
            f"({row['cases']} cases)"
        )
