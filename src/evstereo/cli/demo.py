"""``evstereo demo``: the whole pipeline on a sequence made on the spot, or on a user's pair."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from evstereo.cli.app import app
from evstereo.errors import ConfigError


@app.command("demo")
def demo(
    out: Annotated[Path, typer.Option("--out", help="Folder for the outputs.")] = Path(
        "evstereo-demo"
    ),
    left: Annotated[
        Path | None, typer.Option("--left", help="Your rectified intensity image.")
    ] = None,
    events: Annotated[
        Path | None, typer.Option("--events", help="Your right camera's event file.")
    ] = None,
    t_us: Annotated[
        int | None, typer.Option("--t-us", help="The image's time on the event clock.")
    ] = None,
    exposure_us: Annotated[
        tuple[int, int] | None,
        typer.Option("--exposure-us", help="START END of the image's exposure (enables EDI)."),
    ] = None,
    model: Annotated[str, typer.Option(help="Stereo model: a shipped name or a path.")] = "default",
    seed: Annotated[int, typer.Option(help="Seed of the synthetic sequence.")] = 0,
) -> None:
    """Reconstruct, predict disparity, align the events, deblur, and write report.html."""
    from evstereo.demo import run_demo, user_inputs
    from evstereo.fileio import check_output_folder

    check_output_folder(out)
    if (left is None) != (events is None):
        raise ConfigError("give both --left and --events (your own pair), or neither")
    inputs = None
    if left is not None and events is not None:
        inputs = user_inputs(left, events, t_us=t_us, exposure_us=exposure_us)
    result = run_demo(out, inputs=inputs, model=model, seed=seed)
    typer.echo(f"{result.num_events} events; report: {result.report_path} ({result.seconds:.0f} s)")
    for row in result.metrics:
        values = ", ".join(f"{k} {v:.3f}" for k, v in row.items() if isinstance(v, float))
        typer.echo(f"  {row['step']}: {values}")
